"""Playing games: the one game loop every competition, trainer and benchmark calls, and matches over it."""
