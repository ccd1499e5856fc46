"""What every ``fingersim`` command shares: the two consoles, the one-line failures, the bar.

Exit codes: 0 done, 1 the run did not reach its end (a numerical failure, or a guard stopped it;
what ran is written), 2 bad input (one line naming the field, its value and what is allowed),
130 interrupted.
"""
from __future__ import annotations

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from fingersim.errors import CaseError

out_console = Console()
err_console = Console(stderr=True)


def say(text: str) -> None:
    """One line on stdout, as it is (no markup, no wrapping, no highlighting)."""
    out_console.print(text, markup=False, highlight=False, soft_wrap=True)


def say_error(label: str, err: BaseException | str, colour: str = "bold red") -> None:
    """One line on stderr: ``label: message``. The message is text, not markup: units in
    brackets ("[s]") must survive."""
    err_console.print(f"[{colour}]{label}:[/] {escape(str(err))}", highlight=False, soft_wrap=True)


def fail_input(err: CaseError) -> None:
    say_error("error", err)
    raise typer.Exit(2)


def fail_numerics(err: BaseException, label: str = "numerical failure") -> None:
    say_error(label, err)
    raise typer.Exit(1)


def progress_bar() -> Progress:
    return Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                    TimeElapsedColumn(), TimeRemainingColumn(), console=err_console, transient=True,
                    disable=not err_console.is_terminal)
