"""Gymnasium wrappers applied by the env factory."""
