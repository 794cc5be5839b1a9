"""Judging policies: ``swimenv evaluate`` (``evaluate``, its ``figures``) and
``swimenv demo``."""
