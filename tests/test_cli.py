"""The command line's conventions (issue 19): every option documented with its default, one
list syntax that never swallows the positional, ``--version``, no single-dash long options."""

from __future__ import annotations

import argparse

import pytest

from nonholo_envs import __version__
from nonholo_envs.cli import build_parser, main, split_list


def _parsers(parser: argparse.ArgumentParser, path: str = "nonholo"):
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{path} {name}")


PARSERS = list(_parsers(build_parser()))


def test_every_parser_shows_defaults_and_every_option_has_help():
    assert len(PARSERS) >= 12  # nonholo, 9 commands, benchmark run / report
    for path, parser in PARSERS:
        assert issubclass(parser.formatter_class, argparse.ArgumentDefaultsHelpFormatter), path
        assert "``" not in (parser.description or ""), path
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            assert action.help, f"{path} {action.option_strings or action.dest} has no help"
            for flag in action.option_strings:  # -f or --long, never -long
                assert flag.startswith("--") or len(flag) == 2, f"{path} {flag}"


def test_help_shows_the_defaults_as_typed(capsys):
    with pytest.raises(SystemExit):
        main(["card", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: nominal)" in text and "(default: 100)" in text
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: ppo)" in text and "(default: None)" not in text


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == (
        f"nonholo-envs {__version__}")


def test_lists_are_comma_separated_or_repeated_and_keep_the_positional():
    parser = build_parser()
    a = parser.parse_args(["compare", "--policies", "lean,thesis", "--env-kwargs",
                           "reference:line,rotor_penalty:[0.3,0.5]", "nonholo/DiskTrack-v0"])
    b = parser.parse_args(["compare", "--policies", "lean", "--policies", "thesis",
                           "--env-kwargs", "reference:line", "--env-kwargs",
                           "rotor_penalty:[0.3,0.5]", "nonholo/DiskTrack-v0"])
    for args in (a, b):
        assert args.env == "nonholo/DiskTrack-v0" and args.policies == ["lean", "thesis"]
        assert args.env_kwargs == ["reference:line", "rotor_penalty:[0.3,0.5]"]
    card = parser.parse_args(["card", "x", "--scenarios", "nominal,disturbed"])
    assert card.scenarios == ["nominal", "disturbed"]
    assert parser.parse_args(["card", "x"]).scenarios == ["nominal"]
    im = parser.parse_args(["imitate", "nonholo/DiskTrack-v0", "--net-arch", "256,128"])
    assert im.net_arch == [256, 128]


def test_split_list_respects_brackets_and_quotes():
    assert split_list("a:1,b:(8, 12),c:{'x': [1, 2]},d:'p,q'") == [
        "a:1", "b:(8, 12)", "c:{'x': [1, 2]}", "d:'p,q'"]
    assert split_list("one") == ["one"] and split_list(" a , b ,") == ["a", "b"]


def test_space_separated_lists_are_refused_with_the_syntax(capsys):
    with pytest.raises(SystemExit) as done:
        main(["train", "nonholo/DiskTrack-v0", "--hyperparams", "n_steps:128", "n_epochs:1"])
    err = capsys.readouterr().err
    assert done.value.code == 2
    assert "unrecognized arguments: n_epochs:1 (a list is one argument, comma-separated" in err


def test_compare_defaults_to_the_tasks_analytic_controllers(tmp_path, capsys):
    assert main(["compare", "nonholo/CraneTransport-v0", "--episodes", "1", "--out",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| thesis | delta |" in out and "| plan-lqr | delta |" in out


def test_compile_steps_every_env_and_says_so(capsys, monkeypatch):
    import nonholo_envs._compile as compile_module

    made = []
    real = compile_module.gym.make

    def make(env_id, **kwargs):
        made.append((env_id, kwargs.pop("action_mode"), kwargs))
        return real(env_id, action_mode=made[-1][1], **kwargs)

    monkeypatch.setattr(compile_module.gym, "make", make)
    assert main(["compile"]) == 0
    import nonholo_envs

    assert made == [(i, m, kw) for i in nonholo_envs.ENV_IDS
                    for m in nonholo_envs.env_class(i).ACTION_MODES
                    for kw in ({}, *compile_module.OPTION_KERNELS.get(i, ()))]
    assert ("nonholo/DiskPointToPoint-v1", "torque", {"guide": "gramian"}) in made
    err = capsys.readouterr().err
    assert err.startswith("compile: making") and "compile: done in" in err
