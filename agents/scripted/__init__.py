"""The scripted players: no learning, no model; baselines and smoke tests."""
