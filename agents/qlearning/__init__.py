"""Tabular Q-learning (the paper's Q-L, eq. 2): the sparse table (:mod:`~agents.qlearning.table`) and the
player (:mod:`~agents.qlearning.player`)."""
