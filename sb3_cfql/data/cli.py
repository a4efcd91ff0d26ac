"""What the package's command lines (and those of ``benchmarks/``) share.

- :class:`HelpFormatter`: ``--help`` keeps the description's layout and shows every option's default.
- :func:`run_cli`: runs a ``main(argv)`` and turns the errors a user can act on (a configuration, a dataset, a
  saved file, a path, a missing package) into one ``PROG: error: ...`` line on stderr and exit status 2, as
  argparse does for a bad argument, instead of a traceback. A missing package names the extra that installs
  it. ``SB3_CFQL_TRACEBACK=1`` in the environment shows the traceback instead.

The modules run it under ``if __name__ == "__main__": sys.exit(run_cli(main, ...))``, so that ``main(argv)``
called from code and tests keeps raising the exceptions.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
from typing import Any, Callable, Optional, Sequence, Tuple, Type

from sb3_cfql.data.errors import UserInputError

#: top-level module -> the extra of ``pyproject.toml`` that installs it (``pip install -e '.[EXTRA]'``)
EXTRAS = {
    "ray": "bench",
    "rliable": "bench",
    "arch": "bench",
    "pandas": "bench",
    "rl_zoo3": "bench",
    "tensorboard": "bench",
    "matplotlib": "bench",
    "onnx": "export",
    "onnxruntime": "export",
    "onnxscript": "export",
    "imageio": "video",
    "imageio_ffmpeg": "video",
    "minari": "minari",
    "h5py": "the package's own dependencies",
    "sphinx": "docs",
    "myst_parser": "docs",
}
#: modules that no extra installs: what to do instead
NO_EXTRA = {
    "jax": "install jax, flax and optax (pip install jax flax optax), best in a separate venv (benchmarks/README.md)",
    "flax": "install jax, flax and optax (pip install jax flax optax), best in a separate venv (benchmarks/README.md)",
    "optax": "install jax, flax and optax (pip install jax flax optax), best in a separate venv (benchmarks/README.md)",
    "distrax": "install distrax next to jax (pip install distrax)",
}
TRACEBACK_ENV = "SB3_CFQL_TRACEBACK"


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """The description as written (line breaks kept) and ``(default: ...)`` after every option's help (not after
    a required option's, which has none)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if getattr(action, "required", False) or action.default is argparse.SUPPRESS:
            return action.help or ""
        return super()._get_help_string(action) or ""

    def _format_action(self, action: argparse.Action) -> str:
        # argparse shows no help line for an option without help text, so its default would not show either.
        if (
            action.help is None
            and action.option_strings
            and not action.required
            and action.default is not argparse.SUPPRESS
        ):
            action = copy.copy(action)
            action.help = "(default: %(default)s)"
        return super()._format_action(action)


def net_spec(value: str) -> str:
    """An argparse ``type`` for a network size ``DEPTHxWIDTH`` (``"4x512"``): the value, checked."""
    depth, sep, width = value.partition("x")
    if not (sep and depth.isdigit() and width.isdigit() and int(depth) > 0 and int(width) > 0):
        raise argparse.ArgumentTypeError(f"expected DEPTHxWIDTH with positive integers, such as 4x512; got {value!r}")
    return value


def missing_package_message(error: ModuleNotFoundError) -> str:
    """What to install for a missing module: the extra that has it, or the command that installs it."""
    module = (error.name or str(error)).split(".")[0]
    if module in NO_EXTRA:
        return f"the {module!r} package is not installed: {NO_EXTRA[module]}"
    extra = EXTRAS.get(module)
    if extra is None:
        return f"the {module!r} package is not installed ({error}): pip install {module}"
    if extra.startswith("the "):
        return f"the {module!r} package is not installed ({error}): reinstall the package (pip install -e .)"
    return (
        f"the {module!r} package is not installed: install the {extra!r} extra, "
        f"pip install -e '.[{extra}]' in the repository's folder"
    )


def one_line(message: Any) -> str:
    """A message on one line (its lines joined by spaces)."""
    return " ".join(str(message).split())


def user_errors() -> Tuple[Type[BaseException], ...]:
    """The exceptions that report a user's input: the package's :class:`~sb3_cfql.data.errors.UserInputError`
    (a value, a dataset, a saved file) and a missing or misplaced path."""
    return (UserInputError, FileNotFoundError, NotADirectoryError, IsADirectoryError)


def run_cli(
    main: Callable[[Optional[Sequence[str]]], Any],
    prog: str,
    argv: Optional[Sequence[str]] = None,
    errors: Tuple[Type[BaseException], ...] = (),
) -> int:
    """Run ``main(argv)`` as a command line and return its exit status (0, what ``main`` returned when it is an
    int, or 2 after printing a user error).

    :param main: the entry point (``argv`` None: ``sys.argv[1:]``); an int it returns is the exit status
    :param prog: the command's name, printed before ``error:``
    :param argv: the arguments (None: the command line's)
    :param errors: more exception classes that report a user's input (e.g. a hyperparameter file's errors)
    """
    show_traceback = os.environ.get(TRACEBACK_ENV, "").strip().lower() not in ("", "0", "false", "no", "off")
    status = 0
    try:
        result = main(argv)
        status = result if isinstance(result, int) and not isinstance(result, bool) else 0
    except SystemExit as exit_:
        if isinstance(exit_.code, str):  # ``raise SystemExit("message")``: a user error of the command itself
            message = exit_.code
            if message.startswith("[benchmarks] "):
                message = message[len("[benchmarks] ") :]
            print(f"{prog}: error: {one_line(message)}", file=sys.stderr)
            status = 2
        else:  # argparse's own exits (--help, a bad argument) and sys.exit(N)
            raise
    except ModuleNotFoundError as error:
        if show_traceback:
            raise
        print(f"{prog}: error: {missing_package_message(error)}", file=sys.stderr)
        status = 2
    except user_errors() + tuple(errors) as error:
        if show_traceback:
            raise
        print(f"{prog}: error: {one_line(error)}", file=sys.stderr)
        status = 2
    return status
