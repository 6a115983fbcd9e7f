"""Players: anything that maps an observation to an action (see :mod:`agents.base`).

One class per algorithm, whatever the world (:mod:`agents.registry` gives the naming rule):
:mod:`~agents.scripted` (``random``, ``tracker``, ``cpu``), :mod:`~agents.qlearning` (``ql``),
:mod:`~agents.mprl` (``mprl``), :mod:`~agents.mpc` (``mpc``) and :mod:`~agents.dqn` (``dqn``); what each
needs to know about a world is a task in :mod:`agents.tasks`. Spec parameters and their checks are in
:mod:`agents.parameters`, the spec grammar in :mod:`agents.spec`.
"""
