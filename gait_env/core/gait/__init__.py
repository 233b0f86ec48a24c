"""Gaits as data (:mod:`.gaits`), the gait clock and its switch rules (:mod:`.scheduler`), and
the contact plans of many switch candidates at once (:mod:`.switch_batch`)."""
