"""The tyro glue behind ``workbench``: the command line is one tyro app, a Union of command
dataclasses (each with a ``run()``), and this module parses argv into one of them.

- Presets through tyro's own mechanism: a command's default instance (``tyro.conf.subcommand(
  default=...)``) is its dataclass defaults with the chosen ``--preset``'s deltas applied; the preset
  itself is read first by tyro (``return_unknown_args``), so no argv is scanned by hand.
- Errors are one line, built from tyro's parse-error event (``tyro._errors.on_parse_error``; tyro is
  pinned to the version this was written against, as that hook's docs ask), never from its box.
- Help text reads as its docstring's paragraphs: tyro 1.0.17 joins a field docstring's single line breaks before
  it dedents it, so each indented continuation line starts with a space, which its rule keeps as a break (every
  wrapped docstring came out broken mid-sentence); ``_reflowed`` dedents first (``inspect.cleandoc``), then joins.
"""

from __future__ import annotations

import inspect
import json
import re
from dataclasses import dataclass
from typing import Annotated, Any, Callable, Union

import tyro
import tyro._errors as tyro_errors
import tyro._strings as tyro_strings

from ckanio.config.presets import PRESETS
from ckanio.utils.errors import UsageError


_join_single_line_breaks = tyro_strings.remove_single_line_breaks


def _reflowed(helptext: str) -> str:
    """A docstring's text with its single line breaks joined, after its indentation is taken out (module doc)."""
    return _join_single_line_breaks(inspect.cleandoc(helptext))


tyro_strings.remove_single_line_breaks = _reflowed


class _Refused(Exception):
    def __init__(self, prog: str, message: str) -> None:
        super().__init__(message)
        self.prog = prog


def _text(element: Any) -> str:
    return re.sub(r"\s+", " ", str(element)).strip()


def one_line(event: tyro_errors.ParseErrorEvent) -> str:
    """A tyro parse failure as one line of text."""
    if isinstance(event, tyro_errors.UnrecognizedArgs):
        return "Unrecognized options: " + " ".join(event.tokens)
    if isinstance(event, tyro_errors.InstantiationFailure):
        arg = event.argument
        name = ("/".join(arg.lowered.name_or_flags) or str(arg.lowered.metavar)) if arg is not None else "arguments"
        return f"Error parsing {name}: {_text(event.message)}"
    if isinstance(event, tyro_errors.MissingArgs):
        names = [a.arg.lowered.name_or_flags[0] if a.arg.lowered.name_or_flags else str(a.arg.lowered.metavar)
                 for a in event.missing_arguments]
        return "Required options missing: " + ", ".join(names)
    try:
        title, contents = tyro_errors._render(event)
    except KeyError:  # an event this version does not know: its name and fields
        return type(event).__name__
    body = " ".join(t for t in map(_text, contents) if t)
    title = _text(title)
    return body if body.lower().startswith(title.lower()) else f"{title}: {body}" if body else title


def _hook(event: tyro_errors.ParseErrorEvent) -> None:
    raise _Refused(event.prog, one_line(event))


@dataclass
class _PresetChoice:
    preset: str | None = None


def preset_in(argv: list[str]) -> str | None:
    """The ``--preset`` given in argv (tyro reads it; everything else is left for the real parse)."""
    with tyro_errors.on_parse_error(_hook):
        try:
            choice, _ = tyro.cli(_PresetChoice, args=argv, return_unknown_args=True, add_help=False,
                                 console_outputs=False)
        except _Refused:
            return None  # `--preset` without a value: the real parse says so
    return choice.preset


def check_preset(command: str, name: str) -> None:
    if name not in PRESETS:
        raise UsageError(f"workbench {command}: unknown --preset {name!r}; choose from {', '.join(PRESETS)}")


def app_type(commands: dict[str, type], defaults: dict[str, Callable[[], Any]]) -> Any:
    """The Union of every command, each a tyro subcommand (with its default instance where it has one)."""
    members = []
    for name, cls in commands.items():
        marker = (tyro.conf.subcommand(name, default=defaults[name]()) if name in defaults
                  else tyro.conf.subcommand(name))
        members.append(Annotated[cls, marker])
    return Union[tuple(members)]  # type: ignore[return-value]


def parse_app(app: Any, argv: list[str], commands: dict[str, type], prog: str = "workbench") -> Any:
    """argv -> the chosen command's dataclass; a parse failure is a UsageError of one line (exit 2)."""
    try:
        with tyro_errors.on_parse_error(_hook):
            return tyro.cli(app, args=argv, prog=prog)
    except _Refused as e:
        where = e.prog if e.prog.startswith(prog + " ") else _command_path(prog, argv, commands)
        raise UsageError(f"{where}: {e} (see {where} --help)") from None


def _command_path(prog: str, argv: list[str], commands: dict[str, type]) -> str:
    """``workbench train`` (or ``workbench data synth``) from the leading command words of argv."""
    words = [prog]
    if argv and argv[0] in commands:
        words.append(argv[0])
        sub = getattr(commands[argv[0]], "subcommands", ())
        if len(argv) > 1 and argv[1] in sub:
            words.append(argv[1])
    return " ".join(words)


def check_positionals(args: Any, commands: dict[str, type], prog: str = "workbench") -> None:
    """A command whose ``at_least_one`` names a positional tuple needs one value there at least."""
    name = getattr(args, "at_least_one", None)
    if name is not None and not getattr(args, name):
        command = next((c for c, cls in commands.items() if isinstance(args, cls)), "")
        what = {'runs': 'RUN', 'dirs': 'DIR', 'paths': 'PATH'}.get(name, name)
        raise UsageError(f"{prog} {command}: give at least one {what} (see {prog} {command} --help)")




def json_values(d: dict) -> dict:
    """KEY VALUE pairs from the command line with JSON values where they parse as JSON ('[8,16]' -> [8, 16])."""
    out = {}
    for k, v in d.items():
        try:
            out[k] = json.loads(v) if isinstance(v, str) else v
        except json.JSONDecodeError:
            out[k] = v
    return out
