"""Results: the one SQLite store, the records it holds, and the statistics over them (ratings, intervals)."""
