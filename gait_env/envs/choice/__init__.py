"""GaitChoice-v1 and GaitChoiceBlind-v1 (:mod:`.gait_choice`): the agent picks which gait and
when. Beside it its settings (:mod:`.gait_choice_config`), each gait's predicted cost
(:mod:`.choice_costs`), the closed loop stopped at the decision cadence (:mod:`.choice_simulator`)
and the spaces and reward terms (:mod:`.choice_spaces`). They reuse the GaitTransition env's
parts in :mod:`gait_env.envs` (episodes, intervals, rendering), which never import these.
"""
