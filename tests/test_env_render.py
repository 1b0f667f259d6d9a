"""``pingpong render`` writes an animated GIF of scripted episodes; bad arguments are clear errors."""

import json

import imageio.v3 as iio
import pytest

from agents.cli import main


def test_render_writes_gif(tmp_path, capsys):
    out = tmp_path / "ep.gif"
    code = main(["render", "--env", "PingPongOracle-v0", "--episodes", "1", "--width", "80", "--height", "60",
                 "--out", str(out), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    frames = iio.imread(out, index=None)
    # (the GIF writer may merge identical consecutive frames)
    assert 10 < frames.shape[0] <= data["frames"] and frames.shape[1:3] == (60, 80)
    assert data["episodes"][0]["outcome"] in ("return", "net", "out", "miss", "double_bounce")


@pytest.mark.parametrize("args,msg", [(["--episodes", "0"], "episodes"), (["--out", "x.avi"], ".gif"),
                                      (["--env", "Nope-v0"], "unknown env"), (["--policy", "/no/such.zip"], "not found")])
def test_render_bad_arguments(args, msg, capsys):
    assert main(["render", *args]) == 2
    assert msg in capsys.readouterr().err
