"""Recorded episodes: their file format, recording them, and replaying them to check they reproduce."""
