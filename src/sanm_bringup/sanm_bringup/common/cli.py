"""What every command line tool of the project shares: bounded number options and
one line instead of a traceback.

* :class:`ArgumentParser` - argparse's, where a number option must say its
  bounds (``add_argument("--rate", type=float, bounds=(1e-3, 1e3))``): a value
  that is not a number, not finite (nan, inf) or outside them is refused by
  argparse in one line naming the option (exit 2). An ``int`` or ``float``
  option without bounds is a programming error, raised when the parser is made:
  no number option escapes the check (tests/sanm_bringup/test_cli.py holds every
  tool's parser to it).
* :func:`guard` - runs a tool's ``main`` (its argument parsing too: ``--help``
  into a closed pipe): a closed pipe (``bag info ... | head``) ends it quietly
  with 141 (as a shell reports a process ended by SIGPIPE), an ``OSError`` (a
  read-only or full disk, a missing file) is one line naming the path and the
  cause (exit 1), Ctrl-C one line (exit 130), and any other exception one line
  naming it (exit 1; ``SANM_TRACEBACK=1`` shows the traceback).
* :class:`Progress` - a progress line: redrawn in place (``\\r``) on a terminal,
  and elsewhere (a pipe, a log file, CI) a whole line at most every few seconds.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Callable, Sequence

from sanm_common.errors import os_error_line


def bounded(kind: type, low: float, high: float, open_low: bool = False) -> Callable[[str], float]:
    """An argparse ``type`` that reads ``kind`` (int or float) and accepts a finite value
    in [low, high] (``(low, high]`` with ``open_low``)."""
    lo = "(" if open_low else "["
    what = "an integer" if kind is int else "a number"
    span = f"{lo}{low:g}, {high:g}]"

    def parse(text: str):
        try:
            v = kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{what} in {span} expected, got {text!r}") from None
        if kind is float and not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{what} in {span} expected, got {text}")
        if v < low or v > high or (open_low and v == low):
            raise argparse.ArgumentTypeError(f"{text} is outside {span}")
        return v
    parse.__name__ = kind.__name__           # argparse names the type in its messages
    return parse


class ArgumentParser(argparse.ArgumentParser):
    """argparse.ArgumentParser whose int/float options carry ``bounds=(low, high)``
    (``open_low=True``: low itself excluded), checked by :func:`bounded`."""

    def add_argument(self, *args, bounds: Sequence[float] | None = None, open_low: bool = False, **kwargs):
        kind = kwargs.get("type")
        if kind in (int, float):
            if bounds is None:
                raise TypeError(f"{args[0]}: a number option needs bounds=(low, high)")
            kwargs["type"] = bounded(kind, bounds[0], bounds[1], open_low)
        elif bounds is not None:
            raise TypeError(f"{args[0]}: bounds are for int/float options")
        return super().add_argument(*args, **kwargs)

    def add_subparsers(self, **kwargs):
        kwargs.setdefault("parser_class", ArgumentParser)
        return super().add_subparsers(**kwargs)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:300]}" if text else type(exc).__name__


def tool_main(prog: str, parser: Callable[[], argparse.ArgumentParser],
              body: Callable[[argparse.Namespace], int], argv: Sequence[str] | None = None) -> int:
    """The ``main`` of a command line tool: ``body(parser().parse_args(argv))`` under
    :func:`guard`, a :class:`~sanm_common.errors.ConfigError` it raises one line
    ``<prog>: <what>``, exit code 2."""
    from sanm_common.errors import ConfigError

    def run() -> int:
        a = parser().parse_args(argv)
        try:
            return body(a)
        except ConfigError as exc:
            print(f"{prog}: {exc}", file=sys.stderr)
            return 2
    return guard(prog, run)


#: the exit code of a tool whose reader went away (as a shell reports a process ended by SIGPIPE)
CLOSED_PIPE = 141


def _pipe_closed() -> int:
    """The reader of stdout went away (`| head`): say nothing more, and do not let the
    interpreter's final flush of stdout raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return CLOSED_PIPE


def guard(prog: str, main: Callable[[], int]) -> int:
    """Run ``main()`` and turn what it raises into one line on stderr (module docstring)."""
    try:
        code = main()
        sys.stdout.flush()            # (a closed pipe shows here, not in the interpreter's exit)
        return code
    except SystemExit:                # argparse's --help, usage errors: what they printed goes out now
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            raise SystemExit(_pipe_closed()) from None
        raise
    except BrokenPipeError:
        return _pipe_closed()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"{prog}: {os_error_line(exc)}", file=sys.stderr)
        return 1
    except Exception as exc:   # a bug: one line all the same; the traceback on request
        if os.environ.get("SANM_TRACEBACK"):
            raise
        print(f"{prog}: internal error: {_one_line(exc)} (SANM_TRACEBACK=1 shows where)", file=sys.stderr)
        return 1


class Progress:
    """One progress line of a tool (``run``, ``demo``, ``sweep``).

    On a terminal every :meth:`update` redraws the line in place (``\\r``, padded over
    what it drew before). Anywhere else - a pipe, a log file, CI - a carriage return
    would pile every update onto one endless line, so an update prints a whole line, at
    most one every ``every`` s [wall] (the first at once). :meth:`line` prints a line
    that stays (a run done) below the progress; :meth:`end` ends the progress line (a
    newline on a terminal, if one was drawn). ``stream``: default ``sys.stdout`` at the
    time of each call; ``tty``: override the terminal check (tests); ``clock``: [s]."""

    def __init__(self, stream=None, every: float = 2.0, tty: bool | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._stream, self.every, self._tty, self.clock = stream, every, tty, clock
        self._width = 0               # characters of the line drawn in place (a terminal)
        self._last: float | None = None

    @property
    def stream(self):
        return self._stream if self._stream is not None else sys.stdout

    @property
    def tty(self) -> bool:
        if self._tty is not None:
            return self._tty
        try:
            return self.stream.isatty()
        except (AttributeError, ValueError):
            return False

    def update(self, text: str) -> None:
        """Show ``text`` as the current progress."""
        if self.tty:
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
            self.stream.flush()
            return
        now = self.clock()
        if self._last is not None and now - self._last < self.every:
            return
        self._last = now
        self.stream.write(text.rstrip() + "\n")
        self.stream.flush()

    def line(self, text: str) -> None:
        """A line that stays, printed over the progress line (a terminal) or as it is."""
        if self.tty and self._width:
            self.stream.write("\r" + text.ljust(self._width) + "\n")
            self._width = 0
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def end(self) -> None:
        """End the progress line (before the tool's own last lines)."""
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
        self._width = 0
