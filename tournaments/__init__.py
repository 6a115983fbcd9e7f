"""Matches, tournaments, their storage, ratings and reports."""
