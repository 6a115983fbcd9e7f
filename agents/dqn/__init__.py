"""The DQN player (Mnih et al. 2015, the paper's deep-RL baseline), assembled from TorchRL's parts: its
hyper-parameters (:mod:`~agents.dqn.config`), Q-networks (:mod:`~agents.dqn.network`), checkpoint files
(:mod:`~agents.dqn.checkpoint`) and the player (:mod:`~agents.dqn.player`)."""
