"""``pingpong evaluate --video``: frames of the whole episode, and rendering does not change the outcome."""

from __future__ import annotations

import warnings

import imageio.v2 as imageio

from agents.evaluation import evaluate
from agents.golden import SMALL_POLICY


def test_video_has_the_episode_and_same_outcome(tmp_path):
    out = tmp_path / "ep.gif"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        s_video, r_video = evaluate(SMALL_POLICY, episodes=1, seed=3, video=out)
        s_plain, r_plain = evaluate(SMALL_POLICY, episodes=1, seed=3)
    frames = imageio.mimread(out)
    # serve to landing at 30 fps: well over half a second of flight
    assert len(frames) > 20 and frames[0].shape[2] == 3
    assert r_video.records == r_plain.records
    assert s_video["video"] == str(out)
