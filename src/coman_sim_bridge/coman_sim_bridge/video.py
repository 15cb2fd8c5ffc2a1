"""MP4 of a run, rendered offscreen in its own process, never in the 1 kHz loop.

The bridge (`VideoRecorder.offer`) writes a qpos snapshot into a non-blocking pipe every 1/fps of sim time;
a frame is 8 nq bytes (< PIPE_BUF), so a write is atomic or refused, and a renderer that falls behind costs
dropped frames, never a stalled step. The child (`python -m coman_sim_bridge.video`) rebuilds the same model
from the URDF, renders with EGL (no display needed) and encodes with imageio-ffmpeg.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys

import numpy as np

WIDTH, HEIGHT = 640, 480


class VideoRecorder:
    def __init__(self, path: str, nq: int, fps: int = 30, width: int = WIDTH, height: int = HEIGHT):
        self.period = 1.0 / fps
        self._next_time = 0.0
        self._nq = nq
        self.frames = 0
        self.dropped = 0
        env = dict(os.environ)
        env.setdefault("MUJOCO_GL", "egl")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "coman_sim_bridge.video", str(path), "--fps", str(fps), "--nq", str(nq),
             "--width", str(width), "--height", str(height)], stdin=subprocess.PIPE, env=env)
        self._fd = self._proc.stdin.fileno()
        os.set_blocking(self._fd, False)

    def offer(self, sim_time: float, qpos: np.ndarray) -> None:
        """Send `qpos` if a frame is due at `sim_time` (cheap no-op otherwise)."""
        if sim_time + 1e-9 < self._next_time:
            return
        self._next_time += self.period * max(1, int((sim_time - self._next_time) / self.period) + 1)
        try:
            os.write(self._fd, qpos.tobytes())
            self.frames += 1
        except BlockingIOError:
            self.dropped += 1
        except BrokenPipeError:  # the renderer died (its error is in the log); the simulation goes on
            self.dropped += 1

    def close(self, timeout_s: float = 60.0) -> tuple[int, int]:
        """Let the renderer finish the queued frames and the file; returns (frames sent, frames dropped)."""
        with contextlib.suppress(BrokenPipeError):  # the renderer already died: nothing left to flush
            self._proc.stdin.close()
        try:
            self._proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        return self.frames, self.dropped


def _render(path: str, fps: int, nq: int, width: int, height: int) -> int:
    import imageio.v2 as imageio
    import mujoco

    from coman_sim_bridge.model import BASE_BODY, build_model

    model = build_model()
    if model.nq != nq:
        print(f"video: the bridge sends nq={nq}, this model has {model.nq}", file=sys.stderr)
        return 1
    model.vis.quality.offsamples = 0  # no multisampling: ~10x cheaper per frame offscreen
    model.vis.global_.offwidth, model.vis.global_.offheight = max(width, 640), max(height, 480)
    model.vis.headlight.ambient[:] = 0.35
    model.vis.headlight.diffuse[:] = 0.6
    robot = model.geom_bodyid > 0
    model.geom_rgba[robot] = (0.72, 0.74, 0.8, 1.0)  # the URDF gives no colours; light grey reads well on the floor
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = model.body(BASE_BODY).id
    camera.distance, camera.azimuth, camera.elevation = 2.2, 150.0, -15.0
    frame_bytes = 8 * nq
    stdin = sys.stdin.buffer
    with mujoco.Renderer(model, height=height, width=width) as renderer, \
            imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        while True:
            buf = stdin.read(frame_bytes)
            if len(buf) < frame_bytes:  # the bridge closed the pipe: finish the file
                return 0
            data.qpos[:] = np.frombuffer(buf)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)  # the tracking camera follows the subtree CoM
            renderer.update_scene(data, camera)
            writer.append_data(renderer.render())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="render qpos frames from stdin into an MP4")
    parser.add_argument("path")
    parser.add_argument("--fps", type=int, default=30)
    parser.add_argument("--nq", type=int, required=True)
    parser.add_argument("--width", type=int, default=WIDTH)
    parser.add_argument("--height", type=int, default=HEIGHT)
    args = parser.parse_args(argv)
    return _render(args.path, args.fps, args.nq, args.width, args.height)


if __name__ == "__main__":
    sys.exit(main())
