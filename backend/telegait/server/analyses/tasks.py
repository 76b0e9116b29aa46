"""Actors of the analyses domain (reprocessing reuses ``recordings.process`` with force)."""

ACTORS: dict = {}
