"""Policies on seeded episodes: :mod:`.evaluate` (one episode in :mod:`.episode_runner`, the
workers and pool in :mod:`.episode_worker` and :mod:`.episode_pool`, Ray in :mod:`.ray_backend`
and :mod:`.ray_actor`), what it reports (:mod:`.evaluation_report`), and :mod:`.collect` (the
oracle's decisions kept for the cost model)."""
