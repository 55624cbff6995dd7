"""The report's video: an H.264 MP4, 640x480, 30 fps, the active processes drawn on it
(from the robust spec, which the demo and the benchmark run)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest

from dcagen.runtime import EventKind, TraceEvent
from examples.door.loop import DoorLoop
from examples.door.report import EpisodeVideo, active_processes
from examples.door.task import ROBUST_SPEC, DoorTask


def test_active_processes_are_started_and_not_ended() -> None:
    ev = [
        TraceEvent(0, 0.0, EventKind.START, "main"),
        TraceEvent(1, 0.0, EventKind.START, "main.a"),
        TraceEvent(2, 0.5, EventKind.START, "main.b"),
        TraceEvent(3, 1.0, EventKind.DONE, "main.a"),
    ]
    assert active_processes(ev) == ["main", "main.b"]


@pytest.mark.timeout(240)
def test_a_short_clip_is_h264_640x480_at_30_fps_with_the_overlay(tmp_path: Path) -> None:
    path = tmp_path / "clip.mp4"
    clip = EpisodeVideo(path, gif_path=tmp_path / "clip.gif")
    task = dataclasses.replace(DoorTask.from_seed(0), time_limit=1.0)
    loop = DoorLoop(task, ROBUST_SPEC, frame_every=clip.frame_every, frame_size=clip.size, frame_sink=clip)
    try:
        res = loop.run()
    finally:
        clip.close()
    assert res.frames == []  # streamed, not held
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(480, 640, 3) for f in reader]
    assert meta["codec"] == "h264" and meta["size"] == (640, 480) and meta["fps"] == 30.0
    assert len(frames) == clip.frames >= 30  # one second of simulated time
    # The overlay's dark panel at the top left, and the scene elsewhere.
    panel, scene = frames[-1][10:60, 10:200].mean(), frames[-1][300:, 300:].mean()
    assert panel < 0.7 * scene
    assert (tmp_path / "clip.gif").stat().st_size > 0
