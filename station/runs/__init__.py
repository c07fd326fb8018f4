"""Runs of epochs: the epoch runner shared by every run, with its options, blow-up check and
epoch records (``epochs``); the in-process run on the simulated station (``harness``); and the
result folder's format (``results``)."""
