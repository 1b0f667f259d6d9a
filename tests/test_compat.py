"""Renamed flags and names: the old one works as the new one, with a FutureWarning naming the new one."""

import argparse

import pytest

from predictor.compat import renamed_flag, warn_renamed


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="demo")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--obs-mode", choices=("adaptive", "fixed"), default="adaptive")
    p.add_argument("--set", action="append", default=None)
    p.add_argument("--quick", action="store_true")
    renamed_flag(p, "--n", "--episodes")
    renamed_flag(p, "--obs", "--obs-mode")
    renamed_flag(p, "--hp", "--set")
    renamed_flag(p, "--fast", "--quick")
    return p


def test_renamed_flag_parses_as_the_new_one_with_a_warning_naming_it():
    with pytest.warns(FutureWarning, match="'--n' is deprecated .* use '--episodes'"):
        args = _parser().parse_args(["--n", "7"])
    assert args.episodes == 7
    with pytest.warns(FutureWarning, match="use '--obs-mode'"):
        assert _parser().parse_args(["--obs", "fixed"]).obs_mode == "fixed"
    with pytest.warns(FutureWarning, match="use '--set'"):
        assert _parser().parse_args(["--hp", "a=1", "--set", "b=2"]).set == ["a=1", "b=2"]
    with pytest.warns(FutureWarning, match="use '--quick'"):
        assert _parser().parse_args(["--fast"]).quick is True


def test_renamed_flag_keeps_the_new_flags_checks_and_defaults():
    p = _parser()
    assert p.parse_args([]).episodes == 3
    with pytest.raises(SystemExit):
        p.parse_args(["--obs", "nonsense"])
    assert "--n" not in p.format_help()
    with pytest.raises(ValueError, match="'--nope' is not a flag"):
        renamed_flag(p, "--old", "--nope")


def test_warn_renamed_names_both():
    with pytest.warns(FutureWarning, match="env id 'A-v0' is deprecated since 0.2.0 .* use 'B-v0'"):
        warn_renamed("env id", "A-v0", "B-v0")


def test_a_moved_module_forwards_each_name_with_a_warning_and_refuses_unknown_ones():
    import predictor.kalman as old
    from predictor.filters.kalman import FilterConfig

    with pytest.warns(
        FutureWarning, match="'predictor.kalman.FilterConfig' .* use 'predictor.filters.kalman.FilterConfig'"
    ):
        assert old.FilterConfig is FilterConfig
    with pytest.raises(AttributeError, match="no attribute 'nope' .*moved to predictor.filters.kalman"):
        old.nope  # noqa: B018
