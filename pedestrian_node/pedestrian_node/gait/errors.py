"""The gait optimizer's input errors (no CasADi import: the command line catches them)."""


class GaitError(ValueError):
    """An optimization request that cannot be posed."""


class GaitFileError(ValueError):
    """A gait file that cannot be read."""
