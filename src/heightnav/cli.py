"""The ``heightnav`` command: ``heightnav <subcommand> --help`` for each. Each
sub-command is a module of :mod:`heightnav.app`; this module builds the parser from them
and turns bad input into a one-line error."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .app import COMMANDS


class _HelpWithDefaults(argparse.ArgumentDefaultsHelpFormatter):
    """Every flag's help ends with its default, unless the default is empty (None,
    False) or the help already says what happens by default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        empty = action.default is None or action.default is False or \
            action.default == argparse.SUPPRESS  # (0 == False: compare by identity)
        if empty or "default" in text:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpWithDefaults)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    from ._version import __version__

    p = _Parser(prog="heightnav", description="Robot navigation in crowded and constrained "
                "spaces (HEIGHT): simulate, train, evaluate, view, deploy. `heightnav "
                "COMMAND --help` for each command.")
    p.add_argument("--version", action="version", version=f"heightnav {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f".app.{name}", __package__).add_parser(sub)
    return p


EXTRAS = {"torch": "train", "tensorboard": "train", "scipy": "train", "onnx": "export",
          "onnxscript": "export",
          "onnxruntime": "export", "rclpy": "ros", "ray": "ray", "imageio_ffmpeg": "video",
          "pybullet": "bench"}
"""The extra of pyproject.toml that brings each optional top-level package."""


def _extra_for(module: str | None) -> str:
    top = (module or "").split(".")[0]
    extra = EXTRAS.get(top)
    return f"pip install 'heightnav[{extra}]'" if extra else f"pip install {top}"


def main(argv: list[str] | None = None) -> int:
    from .config import ConfigError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ModuleNotFoundError as err:
        # an optional package (torch: the [train] extra; onnxruntime, rclpy, ...): say
        # which, and the extra that brings it; a module of heightnav's own is a bug
        if (err.name or "").startswith("heightnav"):
            raise
        print(f"heightnav {args.command}: error: this needs the package {err.name!r}, "
              f"which is not installed ({_extra_for(err.name)})", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader left early (heightnav models | head): nothing more to say, and no
        # second error when Python flushes stdout at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (ConfigError, ValueError, RuntimeError, OSError) as err:
        # bad input, files, devices: a message, exit code 2. TypeError, KeyError and the
        # like are bugs: they keep their traceback
        print(f"heightnav {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"heightnav {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
