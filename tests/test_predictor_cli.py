"""The data/training/evaluation commands end to end on a tiny world dataset: collect, fit-predictor, eval-predictor."""

import json

import numpy as np
import pytest

from agents.cli import main
from predictor.model import load_model


def _fewer_mpi_balls(monkeypatch) -> int:
    """``pingpong eval-predictor`` reads the shared MPI balls cut to 21 of the 75 with a clear bounce (every
    backspin one, every other topspin one, every 7th spin-free one; the world fit takes about 0.5 s a ball).
    Returns how many it reads."""
    from pingpong_env.world import realdata
    from predictor.evaluate import real_protocol

    every = realdata.load_mpi
    clear = [b for b in every() if real_protocol(b.t, b.pos) is not None]
    keep: set[str] = set()
    for spin, step in (("backspin", 1), ("topspin", 2), ("none", 7)):
        keep |= {b.name for b in [b for b in clear if b.spin == spin][::step]}
    monkeypatch.setattr(realdata, "load_mpi", lambda *a, **k: [b for b in every(*a, **k) if b.name in keep])
    return len(keep)


@pytest.mark.slow
def test_collect_fit_eval_round_trip(tmp_path, capsys, monkeypatch):
    n_real = _fewer_mpi_balls(monkeypatch)
    data = tmp_path / "d.npz"
    assert main(["collect", "--episodes", "40", "--serve", "paper", "--seed", "5", "--out", str(data), "--json"]) == 0
    c = json.loads(capsys.readouterr().out)
    assert c["n"] == 40 and c["with_bounce"] == 40
    model = tmp_path / "m.npz"
    assert main(["fit-predictor", "--data", str(data), "--out", str(model), "--epochs", "60", "--json"]) == 0
    f = json.loads(capsys.readouterr().out)
    assert f["n_used"] >= 30 and f["resid_before_mm"]["median"] < 5.0
    m = load_model(model)
    assert m.adaptive and -1.5 < m.fixed.before.p_x < -0.2 and 0.5 < m.fixed.eta_x < 1.0
    assert 4.0 < m.ref_speed < 8.0  # median speed at the virtual plane [m/s] (the filter's drag reference)
    assert (
        main(
            [
                "fit-predictor",
                "--data",
                str(data),
                "--out",
                str(tmp_path / "mt.npz"),
                "--epochs",
                "60",
                "--targets",
                "true",
                "--json",
            ]
        )
        == 0
    )
    ft = json.loads(capsys.readouterr().out)
    # from the true contact velocities, eta_z is the world table's normal restitution exactly (v_n+ = -e v_n-)
    from pingpong_env.world.bounce import TABLE_REBOUND

    assert ft["n_used"] >= 30 and abs(ft["fixed_params"]["eta_z"] + TABLE_REBOUND.restitution) < 1e-6
    assert (
        main(
            [
                "eval-predictor",
                "--data",
                str(data),
                "--model",
                str(model),
                "--out",
                str(tmp_path / "p"),
                "--spin-presets",
                "topspin",
                "--spin-episodes",
                "12",
                "--world-fit",
                "--json",
            ]
        )
        == 0
    )
    e = json.loads(capsys.readouterr().out)
    for tab, kinds in (("table2", ("bounce", "hit")), ("table4", ("bounce",))):
        for meth in ("poly", "fixed", "adaptive"):
            for k in kinds:
                assert len(e[tab][meth][k]["mean_mm"]) == 2 and len(e[tab][meth][k]["var_mm"]) == 2
                assert all(np.isfinite(e[tab][meth][k]["mean_mm"]))
    # the real-ball protocol on (a third of) the shared MPI balls: every method, overall and per spin set
    assert e["real_info"]["n_balls"] == n_real and set(e["real_info"]["sets"]) == {"none", "topspin", "backspin"}
    for meth in ("adaptive", "fixed", "poly", "physics", "naive"):
        for part in ("all", "none", "topspin", "backspin"):
            r = e["real"][meth][part]
            assert r["n"] >= 5 and 0 < r["median_2d_mm"] < 500 and len(r["mean_abs_mm"]) == 2
    assert e["real"]["adaptive"]["all"]["failed"] == 0
    sp = e["spin_presets"]["topspin"]
    assert sp["n_serves"] == 12 and set(sp) >= {"adaptive", "fixed", "poly", "physics"}
    # this model was fitted on spin-free serves: its spin filter still reads the topspin off the curvature
    assert sp["adaptive"]["spin"]["n"] == 12 and sp["adaptive"]["spin"]["median_rel_err"] < 0.2
    # the world's own model fitted to the same frames predicts every bounce, within a few mm of the truth
    bd = sp["world_fit"]["bounce"]
    assert bd["n"] == 12 and bd["n_failed"] == 0 and max(bd["mean_mm"]) < 15.0
    # topspin has no spin about the direction of flight: held at 0; from the frames up to 30 ms after the bounce
    # (fitted through the world's table contact) the hit within a few mm
    assert sp["world_fit"]["spin_along_fitted"] is False
    ha = sp["world_fit"]["hit_after_bounce"]
    assert ha["n_failed"] == 0 and max(ha["mean_mm"]) < 10.0
    # not told so (all three spin components free), the same exact model loses the hit across: the corkscrew spin
    # the flight before the bounce hardly shows kicks the ball sideways at the rebound
    free = sp["world_fit_axis_free"]
    assert free["hit"]["n"] == sp["world_fit"]["hit"]["n"]
    assert free["hit"]["mean_mm"][0] > 1.5 * sp["world_fit"]["hit"]["mean_mm"][0]
    # and on the real balls, with each ball's drag fitted too (a BatchFit through the real-ball protocol)
    wf = e["real"]["world_fit"]
    assert wf["all"]["n"] == n_real and wf["all"]["failed"] == 0 and wf["all"]["median_2d_mm"] < 30.0
    assert set(wf) == {"all", "none", "topspin", "backspin"}
    assert {p.name for p in (tmp_path / "p").iterdir()} >= {
        "fig5_table2_errors.png",
        "fig6_successive.png",
        "fig7_table4_bounce_errors.png",
    }


def test_bad_arguments_name_the_range(tmp_path, capsys):
    assert main(["collect", "--episodes", "0", "--out", str(tmp_path / "x.npz"), "--json"]) == 2
    assert "--episodes must be in [1, 100000]" in json.loads(capsys.readouterr().out)["error"]
    with pytest.warns(FutureWarning, match="'--n' is deprecated .* use '--episodes'"):
        assert main(["collect", "--n", "0", "--out", str(tmp_path / "x.npz"), "--json"]) == 2
    assert "--episodes must be in [1, 100000]" in json.loads(capsys.readouterr().out)["error"]
    assert main(["collect", "--episodes", "3", "--serve", "lob", "--out", str(tmp_path / "x.npz"), "--json"]) == 2
    assert "mixed" in json.loads(capsys.readouterr().out)["error"]
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"junk")
    assert main(["fit-predictor", "--data", str(bad), "--out", str(tmp_path / "m.npz"), "--json"]) == 2
    assert "not a readable dataset" in json.loads(capsys.readouterr().out)["error"]
    assert (
        main(["fit-predictor", "--data", str(bad), "--out", str(tmp_path / "m.npz"), "--targets", "x", "--json"]) == 2
    )
    assert "'smoother' or 'true'" in json.loads(capsys.readouterr().out)["error"]


def test_a_fit_on_spinning_and_spin_free_serves_keeps_the_baselines_those_of_the_spin_free_ones(tmp_path, capsys):
    """fit-predictor on paper + topspin serves: the maps learn Magnus-free targets (the spin-aware predictor adds
    the Magnus force itself), but the fixed parameters and [14]'s constants, which know no spin, are exactly those
    of a fit on the spin-free file alone (their effective flight after the bounce, where the topspin a spin-free
    ball picks up at the bounce bends it down: q_z2 well below -9.8)."""
    p, t = tmp_path / "p.npz", tmp_path / "t.npz"
    assert main(["collect", "--episodes", "30", "--serve", "paper", "--seed", "3", "--out", str(p), "--json"]) == 0
    assert main(["collect", "--episodes", "30", "--serve", "topspin", "--seed", "3", "--out", str(t), "--json"]) == 0
    capsys.readouterr()
    both, alone = tmp_path / "both.npz", tmp_path / "alone.npz"
    for data, out in (([str(p), str(t)], both), ([str(p)], alone)):
        assert (
            main(["fit-predictor", "--data", *data, "--out", str(out), "--epochs", "20", "--targets", "true", "--json"])
            == 0
        )
        capsys.readouterr()
    mb, ma = load_model(both), load_model(alone)
    assert np.allclose(mb.fixed.as_array(), ma.fixed.as_array()) and np.allclose(mb.poly, ma.poly)
    assert mb.fixed.after.q_z < -10.5
    assert mb.meta["spin"]["magnus_free_targets"]
