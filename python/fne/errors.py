"""Exceptions raised by fne. Each carries fne's own message (which names the file, the place
and what is wrong); the classes also derive from the built-in exception a Python user would
catch (ValueError for bad input, OSError for files)."""


class FneError(Exception):
    """Base class of every error fne raises."""


class GeometryError(FneError, ValueError):
    """A packing or particle file that is not valid: ``FILE: PLACE: PROBLEM``."""


class SettingError(FneError, ValueError):
    """A setting that does not make sense (its name and the valid range in the message)."""


class InfeasibleError(FneError):
    """No repulsive force network satisfies the constraints (or the ensemble is unbounded
    or the constraints are inconsistent)."""


class FileError(FneError, OSError):
    """A file that cannot be read or written, or an output directory fne refuses (it holds a
    run or result, is a file, or another fne is writing it)."""
