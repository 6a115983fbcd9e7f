"""MPRL, the paper's Algorithm 1: one iteration of its loop (:mod:`~agents.mprl.step`) and the player that
runs it every step (:mod:`~agents.mprl.player`)."""
