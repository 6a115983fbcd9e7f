"""Playing games: the game loop every competition, trainer and benchmark calls (one game at a time,
:mod:`~tournaments.play.game`; or several at once for a learner that acts on a batch,
:mod:`~tournaments.play.batch`), and matches over it."""
