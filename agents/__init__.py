"""Players: anything that maps an observation to an action (see :mod:`agents.base`)."""
