"""Experiment runners: a gait's run (:mod:`.gait_run`) and a switch's (:mod:`.switch_run`), the
survey, the speed envelope, the switch table and its cases, the figures, the episode trace, the
cost of transport and the process pool they share. Each writes JSON; the plots are in
:mod:`gait_env.plots`, the printing in :mod:`gait_env.commands`.
"""
