"""The harness's input errors, each a :class:`~models.errors.UserError` (the one base the
command line catches), so the same mistake gets the same treatment everywhere. (A machine
file's errors are :class:`models.machine.MachineFileError`, a UserError too.) Also
:class:`Terminated`, what SIGTERM raises in the command line, a kind of Ctrl-C."""

from __future__ import annotations

from models.errors import UserError


class ScenarioError(UserError):
    """A scenario file that cannot be used."""


class DesignError(UserError):
    """A designs file, a design name or a parameter override that cannot be used."""


class SignalFileError(UserError):
    """A signal file or recorded log that cannot be used."""


class RunDirectoryError(UserError):
    """A run directory that cannot be read, or a destination a run may not replace."""


class AcceptanceError(UserError):
    """Acceptance limits that cannot be checked (a configuration error, not a failed limit)."""


class SweepError(UserError):
    """A benchmark sweep that cannot be set up."""


class CosimError(UserError):
    """A co-simulation that failed; the message holds the FMU's log."""


class OptionError(UserError):
    """A command-line option with a value that cannot be used."""


class DestinationError(OptionError):
    """A destination (a file or folder to write) that cannot be written or may not be replaced."""




class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C's KeyboardInterrupt would be, so the same clean-up runs
    (the command line turns it into exit status 143)."""
