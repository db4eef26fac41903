"""The error every dataset importer raises."""


class DatasetError(ValueError):
    """A dataset file that cannot be used; the message names the file and the problem."""
