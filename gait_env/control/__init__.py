"""The controller on the robot: the MPC step and gait clock (:mod:`.controller`), the compiled
leg-control tick (:mod:`.leg_tick`) and its numpy twin (:mod:`.leg_tick_twin`), the whole-body
stance map (:mod:`.whole_body`), the candidates' evaluation for a gait switch
(:mod:`.candidate_eval`) and the closed loop that owns robot and controller (:mod:`.closed_loop`).
"""
