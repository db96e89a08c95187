"""Exceptions raised by segpromp.

Every error caused by bad input is a :class:`ValueError` subclass, so callers that
already catch ``ValueError`` keep working, and each is raised with a message that
names the argument, what was expected and what was received.
"""

from __future__ import annotations

from sklearn.exceptions import NotFittedError as _SklearnNotFittedError

__all__ = ["SegprompError", "ValidationError", "NotFittedError", "ModelFileError", "DataFileError", "InfeasibleError"]


class SegprompError(ValueError):
    """Base class of every error segpromp raises on purpose."""


class ValidationError(SegprompError):
    """An argument has the wrong shape, type, range or content."""


class NotFittedError(SegprompError, _SklearnNotFittedError):
    """A method that needs a fitted estimator was called before ``fit``.

    Also a :class:`sklearn.exceptions.NotFittedError`, so scikit-learn tooling treats it as its own.
    """


class ModelFileError(SegprompError):
    """A model file is not a segpromp model, is corrupted or has an unknown format."""


class DataFileError(SegprompError):
    """A trajectory or dataset file is missing, empty or malformed."""


class InfeasibleError(SegprompError):
    """A constrained adaptation (e.g. obstacle avoidance) has no feasible solution."""
