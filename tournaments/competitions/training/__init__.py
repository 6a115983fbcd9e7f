"""The one trainer, for every learning player (tabular Q-L and MPRL, DQN): ``arena train``, the paper's
experiments (Figures 3 and 4) and the shipped checkpoints all learn here.

The learner plays the right paddle against an opponent (a player, or the Atari CPU) game after game
through the one game loop, learning from every step, until ``episodes`` games or ``steps`` env steps are
played (the game in progress is finished). Game ``i`` (0-based) is seeded with ``derive_seed(seed, i)``, as
game ``i`` of a match is, so a training run of N episodes plays the games of a learning match of N games.
An *episode* is one game to 21, as in the paper; the learning curve is the game reward (own points −
opponent points) per episode.

Its parts: :mod:`.config` (the checked :class:`~tournaments.results.configs.TrainingConfig` of a run),
:mod:`.pool` (the learner and its opponents, a pool's fixtures, prioritized fictitious self-play and the
learner's snapshots), :mod:`.evaluation` (the greedy evaluations and the evidence that picks the best
learner) and :mod:`.loop` (the games played one by one or in a batch, each stored as it ends).
"""
