"""The selectors a policy name stands for: the analytic ones (:mod:`.selectors`, the oracle's
workers in :mod:`.oracle_pool`), the policies ``evaluate`` builds from their names
(:mod:`.policies`), and the learned cost model (:mod:`.cost_model`) with its data
(:mod:`.decision_data`)."""
