"""Runs of epochs: the epoch harness that saves, locks and resumes (``harness``) and the result
folder's format (``results``)."""
