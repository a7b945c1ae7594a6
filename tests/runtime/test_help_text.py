"""Every option of the `deixis` CLI says what it does: a reader of `--help` must not have to read the code.

Walks every argparse parser the CLI builds (the built-in commands and every registered sub-command, nested
sub-commands included) and every bench's own options (a bench parses its argv itself, so its parser is seen
by recording what it declares while it answers `--help`).
"""

from __future__ import annotations

import argparse
import contextlib
import io

import pytest

from deixis_runtime import registry
from deixis_runtime.cli import parser


def _walk(p: argparse.ArgumentParser):
    yield p
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):  # aliases map to the same parser
                yield from _walk(sub)


def _missing(p: argparse.ArgumentParser) -> list[str]:
    return [f"{p.prog} {'/'.join(a.option_strings) or a.dest}" for a in p._actions
            if not isinstance(a, argparse._HelpAction | argparse._SubParsersAction)
            and (not a.help or not a.help.strip()) and a.help != argparse.SUPPRESS]


def test_every_option_of_every_command_has_help_text():
    missing = [m for p in _walk(parser(with_plugins=True)) for m in _missing(p)]
    assert not missing, "options without help text:\n" + "\n".join(missing)


@pytest.mark.parametrize("name", registry.names(registry.BENCHES))
def test_every_option_of_every_bench_has_help_text(name, monkeypatch):
    seen: list[argparse.ArgumentParser] = []
    real_init = argparse.ArgumentParser.__init__

    def init(self, *args, **kwargs):
        real_init(self, *args, **kwargs)
        seen.append(self)

    monkeypatch.setattr(argparse.ArgumentParser, "__init__", init)
    fn = registry.load(registry.BENCHES, name)
    with contextlib.redirect_stdout(io.StringIO()) as out, pytest.raises(SystemExit):
        fn(["--help"])
    assert seen and "usage:" in out.getvalue()
    missing = [m for p in seen for m in _missing(p)]
    assert not missing, "options without help text:\n" + "\n".join(missing)


def test_bench_help_lists_every_bench_by_name():
    text = parser(with_plugins=False)._subparsers._group_actions[0].choices["bench"].format_help()
    for name in registry.names(registry.BENCHES):
        assert name in text


def test_bench_name_help_is_that_bench_s_options_and_an_unknown_name_is_one_line(capsys):
    from deixis_runtime.cli import main

    assert main(["bench", "bus", "--help"]) == 0
    assert "--round-trips" in capsys.readouterr().out
    assert main(["bench", "nope"]) == 2
    assert capsys.readouterr().err == (
        f"deixis bench: no bench named 'nope'; known: {', '.join(registry.names(registry.BENCHES))}\n")
