"""Figures of the studies (matplotlib): shared helpers (:mod:`.plotting`) and one module per
study (envelope, switch table, episode trace, cost of transport).
"""
