"""Playing games and everything built on them, layer on layer: play → results → competitions → reports → batch."""
