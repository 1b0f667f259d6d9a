"""`pingpong predict`: bad CSV files exit 2 naming the problem, NaN frames are dropped, and --until uses exactly the
frames with t <= UNTIL (checked against feeding the predictor those frames directly, not through the CLI)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.cli import main
from predictor import make_predictor
from predictor.flight import PAPER_TABLE1, propagate

# A known flight: the paper's model from a serve-like state, 120 Hz frames with 1 mm of camera noise.
T = np.round(np.arange(0.0, 0.25, 1 / 120), 6) + 10.0  # on a clock that does not start at 0
_POS, _ = propagate(np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.2, 1.0]), PAPER_TABLE1.before, T - T[0])
POS = _POS + np.random.default_rng(4).normal(0.0, 0.001, _POS.shape)


def _write(path: Path, t=T, pos=POS, header: str | None = "t,x,y,z") -> Path:
    rows = [",".join(repr(float(v)) for v in (tt, x, y, z)) for tt, (x, y, z) in zip(t, pos)]
    path.write_text(((header + "\n") if header else "") + "\n".join(rows) + "\n")
    return path


def _direct(t: np.ndarray, pos: np.ndarray, method: str = "adaptive") -> dict:
    """What `predict --json` must say, computed by feeding make_predictor the frames here."""
    from predictor.commands import prediction_to_dict

    p = make_predictor(method)
    for tt, x in zip(t, pos):
        p.update(float(tt), x)
    return json.loads(json.dumps(prediction_to_dict(p.predict(), method)))


def _run(capsys, args: list[str], as_json: bool) -> tuple[int, str]:
    """Exit status and the error (from {"error"} on stdout with --json, from stderr without)."""
    rc = main(["predict", *args] + (["--json"] if as_json else []))
    out, err = capsys.readouterr()
    if rc == 0:
        return rc, out
    if as_json:
        assert err == ""
        return rc, json.loads(out)["error"]
    assert out == "" and err.startswith("pingpong predict: error: ")
    return rc, err


def _rows(k: int = 8) -> list[str]:
    return [",".join(repr(float(v)) for v in (tt, x, y, z)) for tt, (x, y, z) in zip(T[:k], POS[:k])]


BAD_CSVS = {
    # name: (file text, what the error must say)
    "header without z": ("t,x,y\n" + "\n".join(r.rsplit(",", 1)[0] for r in _rows()) + "\n", ["no column 'z'", ":1:"]),
    "z column renamed": ("t,x,y,height\n" + "\n".join(_rows()) + "\n", ["no column 'z'", "t, x, y, z"]),
    "three columns, no header": ("\n".join(r.rsplit(",", 1)[0] for r in _rows()) + "\n", ["expected 4 columns", ":1:"]),
    "short row": ("t,x,y,z\n" + "\n".join(_rows()[:4]) + "\n10.5,0.1,0.2\n", ["expected 4 columns", ":6:"]),
    "letters in x": ("t,x,y,z\n" + "\n".join(_rows()[:3]) + "\n10.03,abc,0.1,0.3\n", ["column 'x'", "'abc'", ":5:"]),
    # a bad first data row right after the header is an error too, not a second header to skip
    "bad first row": ("t,x,y,z\n10.0,0.1,oops,0.3\n" + "\n".join(_rows()[1:]) + "\n", ["column 'y'", "'oops'", ":2:"]),
    "empty cell": ("t,x,y,z\n" + "\n".join(_rows()[:3]) + "\n10.03,0.1,,0.3\n", ["column 'y'", "''", ":5:"]),
    "repeated time": (
        "t,x,y,z\n" + "\n".join(_rows()[:3] + [_rows()[2]]) + "\n",
        ["strictly increase", ":5:", "line 4"],
    ),
    "time going back": ("t,x,y,z\n" + "\n".join(_rows()[:4] + [_rows()[1]]) + "\n", ["strictly increase", ":6:"]),
    "nan time": ("t,x,y,z\n" + "\n".join(_rows()[:3]) + "\nnan,0.1,0.1,0.3\n", ["not finite", ":5:"]),
    "too few rows": (
        "t,x,y,z\n" + "\n".join(_rows(3)) + "\n",
        ["too few frames", "3 with a finite position", "at least 5"],
    ),
    "too few finite rows": (
        "t,x,y,z\n" + "\n".join(_rows(4) + [f"{float(T[k])!r},nan,nan,nan" for k in range(4, 12)]) + "\n",
        ["too few frames", "4 with a finite position", "8 frames with a NaN"],
    ),
    "empty file": ("", ["no t,x,y,z rows"]),
    "only header and comments": ("# recorded by camera 2\nt,x,y,z\n\n# nothing\n", ["no t,x,y,z rows"]),
}


@pytest.mark.parametrize("as_json", [True, False], ids=["json", "plain"])
@pytest.mark.parametrize("name", list(BAD_CSVS))
def test_bad_csv_exits_2_naming_the_problem(tmp_path, capsys, name, as_json):
    text, needles = BAD_CSVS[name]
    f = tmp_path / "ball.csv"
    f.write_text(text)
    rc, err = _run(capsys, ["--csv", str(f)], as_json)
    assert rc == 2, err
    assert str(f) in err
    for needle in needles:
        assert needle in err, (needle, err)


@pytest.mark.parametrize("as_json", [True, False], ids=["json", "plain"])
def test_missing_directory_and_binary_files_exit_2(tmp_path, capsys, as_json):
    rc, err = _run(capsys, ["--csv", str(tmp_path / "nope.csv")], as_json)
    assert rc == 2 and "file not found" in err and "nope.csv" in err
    rc, err = _run(capsys, ["--csv", str(tmp_path)], as_json)
    assert rc == 2 and "not a csv file" in err
    b = tmp_path / "ball.bin"
    b.write_bytes(bytes(range(256)) * 4)
    rc, err = _run(capsys, ["--csv", str(b)], as_json)
    assert rc == 2 and "not a text csv file" in err


@pytest.mark.parametrize("method", ["adaptive", "fixed", "poly"])
def test_nan_frames_are_dropped_like_missing_frames(tmp_path, capsys, method):
    nan_rows = [7, 11, 12, 20]
    pos = POS.copy()
    pos[nan_rows] = np.nan
    pos[15, 1] = np.inf  # one bad coordinate is enough to drop the frame
    f = _write(tmp_path / "ball.csv", pos=pos)
    rc, out = _run(capsys, ["--csv", str(f), "--obs-mode", method], True)
    assert rc == 0, out
    d = json.loads(out)
    assert d["n_dropped"] == 5 and d["frames_used"] == len(T)
    keep = np.ones(len(T), bool)
    keep[nan_rows + [15]] = False
    want = _direct(T[keep], POS[keep], method)  # the frames without the NaN rows at all
    assert {k: d[k] for k in want} == want
    assert d["ready"] and d["bounce"] is not None
    # and not the same as the full flight: the dropped frames were really left out
    assert d["bounce"] != _direct(T, POS, method)["bounce"]


def test_header_names_the_columns_in_any_order(tmp_path, capsys):
    f = tmp_path / "ball.csv"
    rows = [
        f"{k},{float(z)!r},{float(tt)!r},{float(y)!r},{float(x)!r},cam2"
        for k, (tt, (x, y, z)) in enumerate(zip(T, POS))
    ]
    f.write_text("frame, Z (m), T [s], y, X, source\n" + "\n".join(rows) + "\n")
    rc, out = _run(capsys, ["--csv", str(f)], True)
    assert rc == 0, out
    want = _direct(T, POS)
    d = json.loads(out)
    assert {k: d[k] for k in want} == want and d["frames_used"] == len(T)


@pytest.mark.parametrize("method", ["adaptive", "poly"])
def test_until_uses_exactly_the_frames_up_to_that_time(tmp_path, capsys, method):
    f = _write(tmp_path / "ball.csv")
    cases = [
        (float(T[12]), 13),  # on a frame: that frame is used
        (float(T[12]) + 0.004, 13),  # between frames
        (float(T[5]) - 1e-9, 5),  # just before a frame: not used
        (float(T[-1]) + 5.0, len(T)),
    ]  # after the last frame: all of them
    bounces = set()
    for until, n in cases:
        rc, out = _run(capsys, ["--csv", str(f), "--until", repr(until), "--obs-mode", method], True)
        assert rc == 0, out
        d = json.loads(out)
        assert d["frames_used"] == n
        want = _direct(T[T <= until], POS[T <= until], method)
        assert {k: d[k] for k in want} == want
        bounces.add(json.dumps(d["bounce"]))
    assert len(bounces) == 3  # the prediction really depends on the cut (the last two cases use all frames)


@pytest.mark.parametrize("as_json", [True, False], ids=["json", "plain"])
def test_until_before_the_data_or_not_finite_is_an_error(tmp_path, capsys, as_json):
    f = _write(tmp_path / "ball.csv")
    rc, err = _run(capsys, ["--csv", str(f), "--until", "9.5"], as_json)
    assert rc == 2 and "--until 9.5 is before the first frame" in err and "t=10.0" in err and "line 2" in err
    for bad in ("nan", "inf", "-inf"):
        rc, err = _run(capsys, ["--csv", str(f), f"--until={bad}"], as_json)
        assert rc == 2 and "--until must be a finite time" in err, err
    # after the first frame but before enough frames for a prediction
    rc, err = _run(capsys, ["--csv", str(f), "--until", repr(float(T[2]))], as_json)
    assert rc == 2 and "too few frames" in err and f"t <= {float(T[2])!r}" in err and "at least 5" in err
