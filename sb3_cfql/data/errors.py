"""The base class of the package's errors in what a user passed.

:class:`UserInputError` (a ``ValueError``) is the base of :class:`~sb3_cfql.data.dataset.DatasetError`,
:class:`~sb3_cfql.common.save_util.SavedFileError` and :class:`~sb3_cfql.common.validation.HyperparameterError`.
The command lines (:func:`sb3_cfql.data.cli.run_cli`) print such an error as one ``PROG: error: ...`` line with
exit status 2. It lives in the bottom layer so that every layer's errors can derive from it.
"""

from __future__ import annotations

__all__ = ["UserInputError"]


class UserInputError(ValueError):
    """An argument, a dataset or a saved file that the user can fix; the message names what and where."""
