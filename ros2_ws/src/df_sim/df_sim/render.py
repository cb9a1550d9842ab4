"""Looking at a trial: the MuJoCo passive viewer where a display exists, and headless off-screen
rendering of a trial to a GIF (pillow) or MP4 (the `ffmpeg` program) file.

Off-screen rendering needs an OpenGL backend chosen before `mujoco` is first imported in the
process: `configure_headless_gl()` picks EGL when there is no display (Debian packages libegl1 and
libgl1-mesa-dri; on this machine Mesa's EGL works). OSMesa (MUJOCO_GL=osmesa) needs the Debian
package libosmesa6, which is not installed here.
"""

import os
import shutil
import subprocess
import sys

import numpy as np

GL_HELP = ("off-screen rendering needs an OpenGL backend chosen before mujoco is imported: run with "
           "MUJOCO_GL=egl (Debian packages libegl1 libgl1-mesa-dri) or MUJOCO_GL=osmesa (Debian "
           "package libosmesa6)")


class RenderUnavailable(RuntimeError):
    pass


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def configure_headless_gl() -> str:
    """Choose EGL for off-screen rendering when there is no display and MUJOCO_GL is unset.
    Effective only before mujoco's first import; returns the backend in force."""
    if not has_display() and "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "egl")
    return os.environ.get("MUJOCO_GL", "glfw")


class TrialRecorder:
    """Renders frames of a simulation at `fps` of sim time, from a camera that follows the base,
    and writes them to `path` (.gif or .mp4) on close()."""

    def __init__(self, model, path: str, fps: float = 25.0, width: int = 480, height: int = 360,
                 track_body: int = 1, distance: float = 1.8, azimuth: float = 135.0,
                 elevation: float = -20.0):
        import mujoco

        self.path = str(path)
        ext = os.path.splitext(self.path)[1].lower()
        if ext not in (".gif", ".mp4"):
            raise ValueError(f"video path must end in .gif or .mp4, got {self.path!r}")
        if ext == ".mp4" and shutil.which("ffmpeg") is None:
            raise RenderUnavailable("writing .mp4 needs the ffmpeg program (Debian package ffmpeg); "
                                    "use a .gif path instead")
        self._gif = ext == ".gif"
        self.fps = float(fps)
        self.width, self.height = int(width), int(height)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        try:
            self._renderer = mujoco.Renderer(model, self.height, self.width)
        except Exception as e:  # the GL backends raise several kinds of errors
            raise RenderUnavailable(f"{GL_HELP} (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: {e})") from e
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.distance, self._camera.azimuth, self._camera.elevation = distance, azimuth, elevation
        self._track = track_body
        self._next_t = None
        self._frames = []
        self._ffmpeg = None
        self.frames_written = 0
        if not self._gif:
            os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
            self._ffmpeg = subprocess.Popen(
                ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
                 "-s", f"{self.width}x{self.height}", "-r", f"{self.fps}", "-i", "-",
                 "-pix_fmt", "yuv420p", "-vcodec", "libx264", self.path], stdin=subprocess.PIPE)

    def capture(self, data) -> np.ndarray:
        self._camera.lookat[:] = data.xpos[self._track]
        self._renderer.update_scene(data, self._camera)
        image = self._renderer.render()
        if self._gif:
            from PIL import Image

            self._frames.append(Image.fromarray(image).quantize(colors=128, method=Image.Quantize.FASTOCTREE))
        else:
            self._ffmpeg.stdin.write(np.ascontiguousarray(image).tobytes())
        self.frames_written += 1
        return image

    def maybe_capture(self, data, t: float) -> bool:
        """Capture when sim time t has reached the next frame time."""
        if self._next_t is None:
            self._next_t = t
        if t + 1e-9 < self._next_t:
            return False
        self.capture(data)
        self._next_t += 1.0 / self.fps
        return True

    def close(self) -> str:
        if self._gif and self._frames:
            os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
            self._frames[0].save(self.path, save_all=True, append_images=self._frames[1:],
                                 duration=int(round(1000.0 / self.fps)), loop=0)
            self._frames = []
        if self._ffmpeg is not None:
            self._ffmpeg.stdin.close()
            self._ffmpeg.wait()
            self._ffmpeg = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        return self.path


class Viewer:
    """The MuJoCo passive viewer on the simulation's model and data (needs a display)."""

    def __init__(self, model, data):
        if not has_display():
            raise RenderUnavailable("the MuJoCo viewer needs a display (DISPLAY is not set)")
        import mujoco.viewer

        self._handle = mujoco.viewer.launch_passive(model, data)

    @property
    def running(self) -> bool:
        return self._handle is not None and self._handle.is_running()

    def sync(self) -> None:
        if self.running:
            self._handle.sync()

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None
