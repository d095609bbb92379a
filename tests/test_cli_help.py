"""Every flag of every command-line tool says what it does in ``--help``."""

from __future__ import annotations

import argparse
import importlib

import pytest

CLIS = ["gpayn_data.collect", "gpayn_data.enrich", "gpayn_data.hub", "gpayn_data.render", "gpayn_data.inspect",
        "gpayn_data.visualize", "gpayn_data.migrate", "gpayn_data.edit", "gpayn_policies.train",
        "gpayn_policies.evaluate", "gpayn_policies.experiment", "gpayn_policies.grid_merge", "gpayn_policies.diagnose",
        "envs.grasp_demo"]


class _Captured(Exception):
    pass


def _parsers(parser: argparse.ArgumentParser) -> list[tuple[str, argparse.ArgumentParser]]:
    out = [(parser.prog, parser)]
    for action in parser._actions:  # noqa: SLF001 - argparse has no public accessor
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for sub in action.choices.values():
                out += _parsers(sub)
    return out


@pytest.mark.parametrize("module", CLIS)
def test_every_flag_has_a_description(module: str, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[argparse.ArgumentParser] = []

    def capture(self: argparse.ArgumentParser, *args: object, **kwargs: object) -> None:
        seen.append(self)
        raise _Captured

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", capture)
    with pytest.raises(_Captured):
        importlib.import_module(module).main([])
    missing = [f"{prog}: {'/'.join(a.option_strings) or a.dest}"
               for prog, parser in _parsers(seen[0]) for a in parser._actions  # noqa: SLF001
               if not isinstance(a, argparse._HelpAction) and not (a.help or "").strip()]  # noqa: SLF001
    assert not missing, f"flags without a description: {missing}"
