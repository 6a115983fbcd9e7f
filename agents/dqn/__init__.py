"""The DQN player (Mnih et al. 2015, the paper's deep-RL baseline): its hyper-parameters
(:mod:`~agents.dqn.config`), Q-networks (:mod:`~agents.dqn.network`), the learner core that acts, stores and
updates (:mod:`~agents.dqn.learner`, with the loss and target update of :mod:`~agents.dqn.loss`, pinned to
the TorchRL modules of ``tests/dqn_reference.py``), checkpoint files (:mod:`~agents.dqn.checkpoint`),
many games at once (:mod:`~agents.dqn.batch`) and the player (:mod:`~agents.dqn.player`)."""
