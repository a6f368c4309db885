"""The project's error hierarchy.

Every error also inherits the builtin it refines, so callers that do not know
the project can still catch ``ValueError``/``OSError``.  The CLI catches
:class:`PpmcError` at the edge, prints its one-line message and exits with 2.
"""

from __future__ import annotations


class PpmcError(Exception):
    """Base class of all errors raised deliberately by ppmc-verify."""


class InputError(PpmcError, ValueError):
    """Bad user input (file, option, expression).  The CLI exits with code 2."""


class ExpressionError(InputError):
    """An arithmetic string that the safe evaluator refuses."""


class GainSetError(InputError):
    """A gain-set file that is unreadable or violates a rule.

    The message names the key, the offending value and the rule.
    """


class CertificateFormatError(InputError):
    """A certificate file that is unreadable, malformed or of a wrong schema."""


class OutputExistsError(InputError, FileExistsError):
    """An output file exists and ``--force`` was not given."""


class SolverError(PpmcError, RuntimeError):
    """A numerical solver failed in a way that is not a verdict."""
