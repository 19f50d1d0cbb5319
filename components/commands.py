"""What every command of the project shares: its parser, its quiet libraries, its progress.

- :class:`Parser`: ``argparse`` whose errors are one line that says what to do
  (``idobfuzzy run: unrecognized arguments: --fast (see idobfuzzy run --help)``),
  with the command's example under ``--help`` and ``-v`` to show what the
  libraries log;
- :func:`quiet`: the libraries' warnings and log lines (Dask's nanny, the
  dashboard, matplotlib) stay out of the output unless ``-v``;
- :class:`Progress`: runs done out of the total, the elapsed time and an
  estimate of what is left: a tqdm bar on a terminal, one line per finished
  run otherwise, and the wall time at the end;
- :func:`guarded`: a command's ``main`` that reports a missing FMU folder or a
  refused argument in one line instead of a traceback, and its wall time at
  the end.

Command-line tooling only: the FMUs never import this module.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
import warnings
from typing import Callable

__all__ = ["Parser", "quiet", "Progress", "StepProgress", "guarded", "duration"]

#: the libraries whose log lines are silenced below ``-v``
_LOGGERS = ("distributed", "dask", "tornado", "bokeh", "matplotlib", "fmpy")


class Parser(argparse.ArgumentParser):
    """A command's parser: one-line errors, an example in ``--help``, and ``-v``.

    Parameters
    ----------
    prog : str
        How the command is called (``idobfuzzy run``, ``python -m scenarios.run_all``).
    description : str
        One line: what it does.
    example : str
        A command line to copy, shown under ``--help``.
    """

    def __init__(self, prog: str, description: str, example: str):
        super().__init__(prog=prog, description=description,
                         epilog=f"example:\n  {example}",
                         formatter_class=argparse.RawDescriptionHelpFormatter)
        self.add_argument("-v", "--verbose", action="store_true",
                          help="show the libraries' warnings and log lines")

    def error(self, message: str):
        """Exit with status 2 and one line: the problem and where the help is."""
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def quiet(verbose: bool = False) -> None:
    """Keep the libraries' warnings and log lines out of the output (``verbose``: let them)."""
    level = logging.INFO if verbose else logging.ERROR
    logging.basicConfig(level=logging.WARNING, format="%(name)s - %(levelname)s - %(message)s")
    for name in _LOGGERS:
        logging.getLogger(name).setLevel(level)
    if not verbose:
        warnings.simplefilter("ignore")
        # Dask reads the variable at its import, and so do its workers, which inherit it;
        # importing dask here would cost every scenario process about 0.3 s
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
        if "dask" in sys.modules:
            sys.modules["dask"].config.set({"logging.distributed": "error"})


def duration(seconds: float) -> str:
    """``seconds`` as a reader wants it: ``0.42 s``, ``4.8 s``, ``1 min 04 s``."""
    if seconds < 10.0:
        return f"{seconds:.2g} s" if seconds < 1.0 else f"{seconds:.1f} s"
    if seconds < 60.0:
        return f"{seconds:.0f} s"
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest:02d} s"


class Progress:
    """Progress of ``total`` runs: a tqdm bar on a terminal, else a line per finished run.

    Use as a context manager and call :meth:`done` once per finished run; the
    wall time is printed when it closes. The lines go to ``stream`` (stderr by
    default), so a command's results on stdout stay clean.

    Parameters
    ----------
    total : int
    label : str
        What is counted, e.g. ``"monte_carlo"``.
    stream : file, optional
    bar : bool, optional
        Force the tqdm bar (True) or the lines (False); by default a bar on a terminal.
    """

    def __init__(self, total: int, label: str, stream=None, bar: bool | None = None):
        self.total, self.label, self.count = int(total), label, 0
        self.stream = sys.stderr if stream is None else stream
        self.bar = None
        self.start = time.monotonic()
        tty = getattr(self.stream, "isatty", lambda: False)()
        if (tty if bar is None else bar) and self.total > 0:
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, desc=label, file=self.stream, unit="run",
                            dynamic_ncols=True, leave=True)

    def __enter__(self) -> "Progress":
        return self

    def done(self, what: str = "") -> None:
        """One run finished (``what`` names it on the non-terminal line)."""
        self.count += 1
        if self.bar is not None:
            self.bar.update(1)
            return
        elapsed = time.monotonic() - self.start
        left = elapsed / self.count * (self.total - self.count)
        name = f" {what}" if what else ""
        estimate = f", about {duration(left)} left" if self.count < self.total else ""
        print(f"[{self.count}/{self.total}] {self.label}{name} done ({duration(elapsed)} "
              f"elapsed{estimate})", file=self.stream, flush=True)

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.close()
        print(f"{self.label}: {self.count} of {self.total} runs in "
              f"{duration(time.monotonic() - self.start)}", file=self.stream, flush=True)


class StepProgress:
    """The steps of one simulation run as a tqdm bar on stderr: on a terminal only, after
    two seconds, gone when the run ends (the master's ``progress``)."""

    def __init__(self, total: int, enabled: bool | None):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.bar = None
        if self.enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=max(total, 1), unit="step", delay=2.0, leave=False,
                            file=sys.stderr, mininterval=0.2, dynamic_ncols=True)

    def update(self, done: int) -> None:
        if self.bar is not None and done % 64 == 0:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def guarded(main: Callable[[list[str] | None], int], prog: str):
    """``main`` that turns a missing file or folder and a refused value into one line.

    A traceback stays for what is a bug; ``FileNotFoundError``, ``ValueError``
    and the project's ``SimulationError`` end the command with status 1 and
    the message.
    """
    def run(argv=None) -> int:
        from components.runtime.errors import SimulationError
        start = time.monotonic()
        try:
            status = main(argv)
        except (FileNotFoundError, NotADirectoryError, ValueError, SimulationError) as error:
            print(f"{prog}: {error}", file=sys.stderr)
            return 1
        print(f"{prog}: {'done' if status == 0 else f'exit status {status}'} in "
              f"{duration(time.monotonic() - start)}", file=sys.stderr)
        return status
    return run
