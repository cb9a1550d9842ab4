"""Looking at fast-path trials: a trial renders to an animated GIF at the frame rate asked (in a
child process, where the GL backend is chosen before mujoco is imported), df_trial refuses a video
without the fast path, and the trajectory figure's push markers find each push of a back-to-back
series."""

import os
import subprocess
import sys

import numpy as np
import pytest

from df_bringup.scoring import TrialTrace

VIDEO_SCRIPT = r"""
import sys
from df_bringup.fast_loop import LockstepTrial
from df_bringup.trial_config import TrialConfig
trial = LockstepTrial(TrialConfig(map="maps/beam_0.15.yaml", max_time=1.0), video=sys.argv[1],
                      video_fps=10.0, video_size=(96, 54))
result, trace = trial.run()
print(result["video_frames"], len(trace.t), len(trace.base_quaternion))
"""


def test_a_fast_trial_renders_to_a_gif_at_the_frame_rate_asked(tmp_path):
    from PIL import Image

    out = tmp_path / "trial.gif"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", VIDEO_SCRIPT, str(out)], env=env, capture_output=True, text=True,
                          timeout=180, cwd=os.environ.get("DF_ROOT", os.getcwd()))
    if proc.returncode != 0 and "off-screen rendering needs" in proc.stderr:
        pytest.skip("no OpenGL backend: install Debian libegl1 libgl1-mesa-dri (EGL) or libosmesa6")
    assert proc.returncode == 0, proc.stderr[-2000:]
    frames, samples, quaternions = (int(v) for v in proc.stdout.split()[-3:])
    assert frames == 11                     # 1.0 s of sim time at 10 fps, first and last frame included
    assert quaternions == samples > 400     # one orientation per 2 ms control tick
    with Image.open(out) as gif:
        assert gif.n_frames == 11 and gif.size == (96, 54)
        assert gif.info["duration"] == 100
        gif.seek(5)
        assert len(np.unique(np.asarray(gif.convert("RGB")).reshape(-1, 3), axis=0)) > 3   # not blank


def test_df_trial_refuses_a_video_without_the_fast_path(capsys):
    from df_bringup.trial import main

    with pytest.raises(SystemExit) as e:
        main(["--video", "x.gif"])
    assert e.value.code == 2
    assert "--video needs --fast" in capsys.readouterr().err


def test_each_push_of_a_back_to_back_series_is_marked_with_its_peak_force():
    from df_bringup.campaign import push_onsets, push_peak

    t = np.arange(0.0, 3.0, 0.002)
    fy = np.zeros_like(t)
    ramp = np.clip((t - 1.0) / 2.0, 0.0, 1.0)          # an envelope ramping up, as df_sim's pushes do
    for start, end, level in ((1.0, 1.3, -20.0), (1.3, 1.5, 15.0), (1.5, 1.9, -25.0), (2.2, 2.5, -10.0)):
        fy[(t >= start - 1e-9) & (t < end - 1e-9)] = level * (0.5 + 0.5 * ramp[(t >= start - 1e-9) & (t < end - 1e-9)])
    force = np.column_stack([np.zeros_like(t), fy, np.zeros_like(t)])
    trace = TrialTrace(t=t, base_position=np.zeros((len(t), 3)), push_force=force)
    onsets = push_onsets(trace)
    assert np.allclose(t[onsets], [1.0, 1.3, 1.5, 2.2], atol=0.003)
    peaks = [push_peak(trace, k) for k in onsets]
    # The envelope rises, so each push peaks at its last tick: level * (0.5 + 0.5 * (t_end - 1) / 2).
    assert peaks == pytest.approx([-20.0 * 0.5745, 15.0 * 0.6245, -25.0 * 0.7245, -10.0 * 0.8745], abs=0.01)
    assert push_onsets(TrialTrace(t=t, base_position=np.zeros((len(t), 3)))).size == 0   # a bag: no forces
