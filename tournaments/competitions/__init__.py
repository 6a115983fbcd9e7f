"""Competitions, siblings over the one game loop: the round robin, the pendulum league, training and the
paper's experiments, all on one executor (a local process pool or Ray)."""
