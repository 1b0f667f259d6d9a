"""One name per concept on the agents' subcommands: the renamed flags still work for one version and warn naming
the new one; an unknown serve preset or output kind is an error listing the accepted ones; help is one line."""

from __future__ import annotations

import argparse
import re
import warnings

import pytest

from agents.cli import build_parser, main
from pingpong_env.world.serves import PRESETS


def _sub(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


@pytest.mark.parametrize(
    "argv, old, new, dest, value",
    [
        (["train", "--obs", "oracle"], "--obs", "--obs-mode", "obs_mode", "oracle"),
        (["evaluate", "--obs", "raw"], "--obs", "--obs-mode", "obs_mode", "raw"),
        (["evaluate", "--csv", "e.csv"], "--csv", "--out", "out", ["e.csv"]),
        (["evaluate", "--video", "e.gif", "--out", "e.csv"], "--video", "--out", "out", ["e.gif", "e.csv"]),
        (["ablate", "--modes", "adaptive,oracle"], "--modes", "--obs-mode", "obs_mode", ["adaptive,oracle"]),
    ],
)
def test_an_old_flag_still_works_and_warns_naming_the_new_one(argv, old, new, dest, value):
    with pytest.warns(FutureWarning, match=rf"flag '{old}' is deprecated .* use '{new}'"):
        args = build_parser().parse_args(argv)
    assert getattr(args, dest) == value
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new names parse without a warning
        new_argv = [new if a == old else a for a in argv]
        assert getattr(build_parser().parse_args(new_argv), dest) == value
    assert not re.search(rf"{old}(?![-\w])", _sub(argv[0]).format_help())  # the old flag is hidden


@pytest.mark.parametrize("command", ["train", "evaluate", "ablate"])
def test_every_serve_preset_is_accepted_and_an_unknown_one_is_listed(command, capsys):
    for preset in PRESETS:  # rally included
        assert build_parser().parse_args([command, "--serve", preset]).serve == preset
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([command, "--serve", "lob"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "argument --serve: invalid choice: 'lob'" in err and all(repr(p) in err for p in PRESETS)


def test_evaluate_out_takes_a_csv_and_a_video_by_their_suffix(capsys):
    from agents.cli_train import evaluation_outputs

    assert evaluation_outputs(["a.csv", "b.GIF"]) == ("a.csv", "b.GIF")
    assert evaluation_outputs(["v.mp4"]) == (None, "v.mp4") and evaluation_outputs(None) == (None, None)
    with pytest.raises(ValueError, match=r"--out e.txt: unknown output kind '.txt'; accepted: .csv .*\.gif, \.mp4"):
        evaluation_outputs(["e.txt"])
    with pytest.raises(ValueError, match="two per-episode CSV files"):
        evaluation_outputs(["a.csv", "b.csv"])
    assert main(["evaluate", "--policy", "scripted", "--episodes", "1", "--out", "e.json", "--json"]) == 2
    assert "unknown output kind '.json'" in capsys.readouterr().out


def test_train_set_checks_the_task_setting_before_training(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--set", "camera.nois=0.1", "--out", str(run), "--json"]) == 2
    err = capsys.readouterr().out
    assert "unknown task setting(s) camera.nois; accepted:" in err and "camera.noise_std" in err
    assert not run.exists()


@pytest.mark.parametrize("command", ["train", "evaluate", "ablate"])
def test_help_texts_are_one_line_without_history(command):
    for action in _sub(command)._actions:
        text = action.help or ""
        if text == argparse.SUPPRESS:
            continue
        assert "\n" not in text and len(text) <= 160, (action.option_strings, text)
        assert not any(w in text.lower() for w in ("earlier", "formerly", "used to", "was ")), text
