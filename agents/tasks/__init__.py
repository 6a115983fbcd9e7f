"""The worlds as the players' algorithms see them, one module per world (:mod:`~agents.tasks.pong`,
:mod:`~agents.tasks.pendulum`). A task is the world-specific part of a
:class:`~agents.base.TaskPlayer`; each module has one per algorithm, named ``<World><Role>``:

* ``State`` — Q-L's discrete state (``ql``),
* ``Handover`` — that state plus where a model is available and which controller acts there (``mprl``),
* ``Control`` — the model predictive controller alone (``mpc``),
* ``Input`` — the observation as DQN's network sees it (``dqn``).
"""
