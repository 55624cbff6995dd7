"""The report of one door-opening episode: metrics, plots, event timeline, GIF.

:func:`episode_metrics` derives the numbers from an :class:`~examples.door.loop.EpisodeResult`
(phases from the event trace, forces and angles from the recorded signals);
:func:`write_report` writes the folder; :func:`run_demo` runs an episode and reports it
(what ``make demo`` calls)::

    OUT/metrics.json     door angle, time to open, peak wrist force, handle pressed before
                         the pull, the duration of each phase, how the episode ended: its
                         outcome (opened / ended safely / unsafe), cause and failures
    OUT/signals.png      door angle, wrist force, base and arm velocities against time,
                         with the phase boundaries from the events
    OUT/timeline.png     a Gantt chart of every process's life (start to done/fail/stop)
    OUT/trace.jsonl      the event trace, one §3 label per line
    OUT/episode.mp4      a third-person video (H.264, 640x480, 30 fps, real time) with an
                         overlay: simulated time, door angle, wrist force and the
                         processes active at that moment (from the trace)
    OUT/episode.gif      optional: a small, slow animation (every half second)

The video is streamed while the episode runs (:class:`EpisodeVideo` is the loop's
``frame_sink``), so no frame is held in memory; it is encoded by the ffmpeg binary that
the ``imageio-ffmpeg`` wheel ships.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from dcagen.runtime import EventKind, TraceEvent
from examples.door.loop import DoorLoop, EpisodeResult
from examples.door.task import ROBUST_SPEC, RUNNABLE_SPEC, SAFE_SPEC, TASK_GROUP, DoorTask
from examples.door.world import World
from models.params import DOOR
from models.sensors import SensorSuite

#: The task's phases, in order: (label, instance under the task group).
PHASES: tuple[tuple[str, str], ...] = (
    ("visual servoing", "visualserv"),
    ("approach", "approach"),
    ("close gripper", "closegrip"),
    ("press handle", "presshandle"),
    ("door opening", "dooropen"),
)
#: The spec the demo runs: ``--spec`` picks one of these.
SPECS = {"robust": ROBUST_SPEC, "safe": SAFE_SPEC, "runnable": RUNNABLE_SPEC}


def lifetimes(
    trace: tuple[TraceEvent, ...] | list[TraceEvent], end_time: float
) -> list[tuple[str, float, float, str]]:
    """Every activation of every instance: (path, start, end, how it ended:
    ``done``/``fail``/``stop``/``running``)."""
    open_: dict[str, float] = {}
    out: list[tuple[str, float, float, str]] = []
    for ev in trace:
        if ev.kind is EventKind.START:
            open_[ev.instance] = ev.time
        elif ev.instance in open_:
            out.append((ev.instance, open_.pop(ev.instance), ev.time, ev.kind.value))
    for path, t0 in open_.items():
        out.append((path, t0, end_time, "running"))
    order = {ev.instance: i for i, ev in reversed(list(enumerate(trace)))}
    out.sort(key=lambda r: (order.get(r[0], 0), r[1]))
    return out


def phase_durations(trace: tuple[TraceEvent, ...], end_time: float) -> dict[str, dict[str, Any]]:
    lives = {p: (t0, t1, how) for p, t0, t1, how in lifetimes(trace, end_time)}
    out: dict[str, dict[str, Any]] = {}
    for label, inst in PHASES:
        life = lives.get(f"{TASK_GROUP}.{inst}")
        if life is not None:
            t0, t1, how = life
            out[label] = {
                "start": round(t0, 4),
                "end": round(t1, 4),
                "duration": round(t1 - t0, 4),
                "ended": how,
            }
    return out


def episode_metrics(result: EpisodeResult, task: DoorTask) -> dict[str, Any]:
    """The metrics of ``metrics.json`` (see the module docs)."""
    rec = result.recorder
    door = np.asarray(rec.door_angle)
    handle = np.asarray(rec.handle_angle)
    moved = np.nonzero(door > 0.02)[0]
    # How far the handle had been pressed when the door first moved (1 degree): past the
    # latch release means the door opened because it was unlatched.
    handle_at_motion = float(handle[: moved[0] + 1].max()) if moved.size else None
    times = {ev.label: ev.time for ev in result.trace}
    press_done = times.get(f"done({TASK_GROUP}.presshandle)")
    pull_start = times.get(f"start({TASK_GROUP}.dooropen)")
    pressed_first = (
        press_done is not None
        and pull_start is not None
        and press_done <= pull_start
        and (handle_at_motion is None or handle_at_motion >= DOOR.latch_release_angle)
    )
    lives = lifetimes(result.trace, result.sim_time)
    controllers_unended = [p for p, _, _, how in lives if how == "running"]
    verdict = result.verdict
    return {
        "success": result.success,
        "outcome": None if verdict is None else verdict.outcome.value,
        "cause": None if verdict is None else verdict.cause,
        "cause_detail": None if verdict is None else verdict.detail,
        "failures": [
            {"time": round(t, 3), "instance": inst, "reason": why} for t, inst, why in result.failures
        ],
        "robot_at_rest_at_end": result.at_rest,
        "ended_by": result.ended_by,
        "door_angle_deg": round(float(np.rad2deg(result.max_door_angle)), 2),
        "final_door_angle_deg": round(float(np.rad2deg(result.door_angle)), 2),
        "time_to_open_s": None if result.time_to_open is None else round(result.time_to_open, 3),
        "success_angle_deg": round(float(np.rad2deg(task.success_angle)), 1),
        "peak_wrist_force_n": round(result.peak_force, 2),
        "force_limit_n": task.force_limit,
        "handle_pressed_before_pull": bool(pressed_first),
        "handle_max_angle_before_door_moved_rad": None
        if handle_at_motion is None
        else round(handle_at_motion, 4),
        "phases": phase_durations(result.trace, result.sim_time),
        "sim_time_s": round(result.sim_time, 3),
        "wall_time_s": round(result.wall_time, 3),
        "real_time_factor": round(result.sim_time / result.wall_time, 3) if result.wall_time > 0 else None,
        "real_time_factor_cpu": round(result.sim_time / result.cpu_time, 3) if result.cpu_time > 0 else None,
        "events": len(result.trace),
        "instances_not_ended": controllers_unended,
        "qp_solves": len(result.qp_times),
        "qp_failures": result.qp_failures,
        "scene": {k: (round(v, 5) if isinstance(v, float) else v) for k, v in vars(task.scene).items()},
    }


def _phase_lines(ax: Any, trace: tuple[TraceEvent, ...]) -> None:
    for label, inst in PHASES:
        for ev in trace:
            if ev.kind is EventKind.START and ev.instance == f"{TASK_GROUP}.{inst}":
                ax.axvline(ev.time, color="0.5", lw=0.8, ls="--")
                ax.text(
                    ev.time,
                    1.0,
                    " " + label,
                    rotation=90,
                    va="top",
                    ha="left",
                    fontsize=6,
                    transform=ax.get_xaxis_transform(),
                    color="0.3",
                )


def plot_signals(result: EpisodeResult, task: DoorTask, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rec = result.recorder
    t = np.asarray(rec.t)
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    axes[0].plot(t, np.rad2deg(rec.door_angle), label="door")
    axes[0].plot(t, np.rad2deg(rec.handle_angle), label="handle")
    axes[0].axhline(np.rad2deg(task.success_angle), color="g", lw=0.8, ls=":", label="success")
    axes[0].set_ylabel("angle (deg)")
    axes[0].legend(fontsize=7, loc="upper left")
    axes[1].plot(t, rec.force, color="C3")
    axes[1].axhline(task.force_limit, color="r", lw=0.8, ls=":", label="force limit")
    axes[1].set_ylabel("|F| wrist (N)")
    axes[1].legend(fontsize=7, loc="upper left")
    bv = np.asarray(rec.base_vel) if rec.base_vel else np.zeros((0, 3))
    for k, name in enumerate(("ẋ", "ẏ", "yaw rate")):
        axes[2].plot(t, bv[:, k], label=name, lw=0.8)
    axes[2].set_ylabel("base (m/s, rad/s)")
    axes[2].legend(fontsize=7, loc="upper left", ncol=3)
    av = np.asarray(rec.arm_vel) if rec.arm_vel else np.zeros((0, 6))
    for k in range(6):
        axes[3].plot(t, av[:, k], label=f"q{k + 1}", lw=0.8)
    axes[3].set_ylabel("arm (rad/s)")
    axes[3].set_xlabel("simulated time (s)")
    axes[3].legend(fontsize=7, loc="upper left", ncol=6)
    for ax in axes:
        _phase_lines(ax, result.trace)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_timeline(result: EpisodeResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lives = lifetimes(result.trace, result.sim_time)
    rows: list[str] = []
    for p, *_ in lives:
        if p not in rows:
            rows.append(p)
    colours = {"done": "tab:green", "fail": "tab:red", "stop": "tab:orange", "running": "tab:blue"}
    fig, ax = plt.subplots(figsize=(9, 0.22 * len(rows) + 1.2))
    for p, t0, t1, how in lives:
        y = rows.index(p)
        ax.barh(y, max(t1 - t0, 0.02), left=t0, color=colours[how], height=0.7)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([r.removeprefix("main.") for r in rows], fontsize=6)
    ax.invert_yaxis()
    ax.set_xlabel("simulated time (s)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in colours.values()]
    ax.legend(
        handles,
        [f"ended: {k}" if k != "running" else "stopped at episode end" for k in colours],
        fontsize=6,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.08),
        ncol=4,
    )
    ax.set_title("process lifetimes (start to done / fail / stop)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def active_processes(events: Sequence[TraceEvent]) -> list[str]:
    """The instances started and not yet ended after ``events``, in start order."""
    running: dict[str, None] = {}
    for ev in events:
        if ev.kind is EventKind.START:
            running[ev.instance] = None
        else:
            running.pop(ev.instance, None)
    return list(running)


def _short(path: str) -> str:
    return path.removeprefix(TASK_GROUP + ".").removeprefix("main.")


class EpisodeVideo:
    """An H.264 MP4 of the third-person view with the active processes drawn on each frame.

    Use as the loop's ``frame_sink`` with ``frame_every = speed / fps`` and ``frame_size
    = size``; :meth:`close` finishes the file. Every ``gif_every``-th frame (if a
    ``gif_path`` is given) also goes, at half size, into a GIF.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        fps: int = 30,
        size: tuple[int, int] = (640, 480),
        speed: float = 1.0,
        gif_path: Path | str | None = None,
        gif_every: int = 15,
    ) -> None:
        import imageio.v2 as imageio

        self.path = Path(path)
        self.fps, self.size, self.speed = fps, size, speed
        self._writer = imageio.get_writer(
            str(self.path), format="FFMPEG", mode="I", fps=fps, codec="libx264",
            pixelformat="yuv420p", quality=7, macro_block_size=16, ffmpeg_log_level="error",
        )  # fmt: skip
        self.gif_path = None if gif_path is None else Path(gif_path)
        self.gif_every = gif_every
        self._gif: list[npt.NDArray[np.uint8]] = []
        self.frames = 0
        from PIL import ImageFont

        self._font = ImageFont.load_default(size=max(11, size[1] // 34))

    @property
    def frame_every(self) -> float:
        """Simulated seconds between frames."""
        return self.speed / self.fps

    def overlay(
        self, t: float, image: npt.NDArray[np.uint8], events: Sequence[TraceEvent], world: World
    ) -> npt.NDArray[np.uint8]:
        """``image`` with the time, the door angle, the wrist force and the active processes."""
        from PIL import Image, ImageDraw

        img = Image.fromarray(image)
        draw = ImageDraw.Draw(img, "RGBA")
        force = float(np.linalg.norm(world.true_wrench()[:3]))
        door = round(float(np.rad2deg(world.door_angle())), 1) + 0.0  # no "-0.0"
        head = f"t = {t:5.2f} s   door {door:5.1f} deg   |F| {force:5.1f} N"
        if self.speed != 1.0:
            head += f"   (x{self.speed:g})"
        active = [_short(p) for p in active_processes(events)]
        lines = [head, "active processes:", *("  " + a for a in active)]
        lh = self._font.size + 3 if hasattr(self._font, "size") else 14
        w = max(int(draw.textlength(x, font=self._font)) for x in lines) + 12
        draw.rectangle((4, 4, 4 + w, 8 + lh * len(lines)), fill=(0, 0, 0, 150))
        for k, text in enumerate(lines):
            colour = (255, 255, 255) if k < 2 else (150, 230, 150)
            draw.text((10, 6 + lh * k), text, fill=colour, font=self._font)
        return np.asarray(img, dtype=np.uint8)

    def __call__(
        self, t: float, image: npt.NDArray[np.uint8], events: Sequence[TraceEvent], world: World
    ) -> None:
        frame = self.overlay(t, image, events, world)
        self._writer.append_data(frame)
        if self.gif_path is not None and self.frames % self.gif_every == 0:
            self._gif.append(frame[::2, ::2].copy())
        self.frames += 1

    def close(self) -> None:
        self._writer.close()
        if self.gif_path is not None and self._gif:
            import imageio.v2 as imageio

            frames: list[Any] = list(self._gif)
            imageio.mimsave(self.gif_path, frames, duration=self.gif_every / self.fps * self.speed, loop=0)


def write_report(result: EpisodeResult, task: DoorTask, out_dir: Path | str) -> dict[str, Any]:
    """Write the report folder (see the module docs); returns the metrics."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = episode_metrics(result, task)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    with open(out / "trace.jsonl", "w", encoding="utf-8") as f:
        for ev in result.trace:
            f.write(ev.to_json() + "\n")
    plot_signals(result, task, out / "signals.png")
    plot_timeline(result, out / "timeline.png")
    if result.frames:
        import imageio.v2 as imageio

        frames: list[Any] = list(result.frames)
        imageio.mimsave(out / "episode.gif", frames, duration=0.15, loop=0)
    return metrics


def run_demo(
    out_dir: Path | str,
    seed: int = 0,
    *,
    spec: Path | str = ROBUST_SPEC,
    jammed_latch: bool = False,
    family: str = "legacy",
    video: bool = True,
    gif: bool = False,
    sensors: SensorSuite | None = None,
) -> dict[str, Any]:
    """Run one randomised episode (``sample_scene(seed)``) from the spec and write its report
    (the video and, optionally, the GIF streamed while it runs)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    task = DoorTask.from_seed(seed, jammed_latch=jammed_latch, family=family)
    clip = EpisodeVideo(out / "episode.mp4", gif_path=out / "episode.gif" if gif else None) if video else None
    loop = DoorLoop(
        task,
        spec,
        sensors=sensors,
        frame_every=None if clip is None else clip.frame_every,
        frame_size=(640, 480) if clip is None else clip.size,
        frame_sink=clip,
    )
    try:
        result = loop.run()
    finally:
        if clip is not None:
            clip.close()
    return write_report(result, task, out)


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description="run the door-opening demo and write its report")
    ap.add_argument("out_dir", nargs="?", default="build/door-report")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--spec", choices=tuple(SPECS), default="robust",
                    help="door_opening_robust.dca (failure paths; default), _safe or _runnable")  # fmt: skip
    ap.add_argument("--safe", action="store_true", help="the same as --spec safe")
    ap.add_argument("--family", default="legacy", help="the scenario family of sample_scene (models.scene)")
    ap.add_argument("--jammed-latch", action="store_true")
    ap.add_argument("--sensors", choices=("realistic", "ideal"), default="realistic",
                    help="sensor models on (seeded with --seed) or ideal sensors")  # fmt: skip
    ap.add_argument("--no-video", action="store_true", help="skip the MP4 (faster)")
    ap.add_argument("--gif", action="store_true", help="also write a small GIF")
    args = ap.parse_args()
    m = run_demo(
        args.out_dir,
        args.seed,
        spec=SAFE_SPEC if args.safe else SPECS[args.spec],
        jammed_latch=args.jammed_latch,
        family=args.family,
        video=not args.no_video,
        gif=args.gif,
        sensors=SensorSuite.realistic(args.seed) if args.sensors == "realistic" else None,
    )
    print(
        json.dumps(
            {
                k: m[k]
                for k in (
                    "success",
                    "outcome",
                    "cause",
                    "ended_by",
                    "door_angle_deg",
                    "time_to_open_s",
                    "peak_wrist_force_n",
                    "handle_pressed_before_pull",
                )
            },
            indent=2,
        )
    )
    print(f"report: {args.out_dir}")


if __name__ == "__main__":
    main()
