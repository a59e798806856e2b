"""Headless frames of a kitchen: the robot's camera view, a top-down view, captions, and GIF/MP4 files.

Every image comes from PyBullet's software `ER_TINY_RENDERER`, so rendering needs no display and no
GPU. The camera view is what the robot's percept reasons about: the eye at `KitchenWorld.eye`, looking
along the heading, with the world's horizontal field of view. The top-down view is rendered once per
world state (door angles, object poses, switches) and the robot is drawn onto it, so a move or a turn
costs one camera render, not two.
"""

from __future__ import annotations

import functools
import importlib.util
import io
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from kitchen_sim.core.files import ordinary_mode, write_bytes_atomically
from kitchen_sim.core.mdp import Pose
from kitchen_sim.core.visibility import HEADING_VECTORS
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.camera import CAMERA_SIZE, camera_frame, rgba_to_rgb
from kitchen_sim.sim.world import ROBOT_RADIUS, KitchenWorld

TOP_SIZE = 240
"""Side of the square top-down view, in pixels."""
CAPTION_HEIGHT = 30
"""Height of the caption strip under each composed frame, in pixels."""
TOP_HEIGHT = 25.0
"""Metres above the floor of the top-down camera: far enough that its perspective is nearly orthographic."""
MARGIN = 0.3
"""Metres of floor shown around the kitchen's outline in the top-down view."""
HIDDEN = (-100.0, -100.0, -10.0)
"""Where the robot body waits while the top-down background is rendered without it."""
END_HOLD = 2.0
"""Seconds a video's last frame stays up: it shows how the episode ended ("task complete"), which
at the ordinary frame rate flashes by before a looping GIF starts again."""


class TopDownView:
    """The kitchen seen from above, with the robot drawn at its pose.

    The background is re-rendered only when the world signature changes, so a whole episode usually
    costs one or two renders.

    Args:
        world: The world.
        size: Side of the square image in pixels.
    """

    def __init__(self, world: KitchenWorld, size: int = TOP_SIZE) -> None:
        self.world = world
        self.size = size
        outline = np.asarray(world.manifest["outline"], dtype=float)
        lo, hi = outline.min(axis=0) - MARGIN, outline.max(axis=0) + MARGIN
        self.centre = (lo + hi) / 2
        self.half = float(max(hi - lo)) / 2
        self._background: dict[int, np.ndarray] = {}

    def pixel(self, x: float, y: float) -> tuple[float, float]:
        """Return the image position of a floor point (+x right, +y up).

        Args:
            x: Metres along x.
            y: Metres along y.

        Returns:
            (column, row) in pixels.
        """
        scale = self.size / (2 * self.half)
        return ((x - self.centre[0]) * scale + self.size / 2, self.size / 2 - (y - self.centre[1]) * scale)

    def _render_background(self) -> np.ndarray:
        world = self.world
        c = world.client
        cx, cy = self.centre.tolist()
        pybullet.resetBasePositionAndOrientation(world.robot, HIDDEN, (0, 0, 0, 1), physicsClientId=c)
        view = pybullet.computeViewMatrix([cx, cy, TOP_HEIGHT], [cx, cy, 0.0], [0, 1, 0])
        fov = math.degrees(2 * math.atan(self.half / TOP_HEIGHT))
        projection = pybullet.computeProjectionMatrixFOV(fov, 1.0, TOP_HEIGHT - 4.0, TOP_HEIGHT + 1.0)
        try:
            image = pybullet.getCameraImage(self.size, self.size, view, projection,
                                            renderer=pybullet.ER_TINY_RENDERER,
                                            flags=pybullet.ER_NO_SEGMENTATION_MASK, physicsClientId=c)
        finally:
            world.sync_robot()
        return rgba_to_rgb(image[2], self.size, self.size)

    def frame(self, pose: Pose | None = None) -> np.ndarray:
        """Render the view with the robot, its heading and its field of view drawn in.

        Args:
            pose: The robot pose to draw; the world's pose if None.

        Returns:
            A (size, size, 3) uint8 image.
        """
        world = self.world
        key = world.signature
        if key not in self._background:
            self._background[key] = self._render_background()
        image = Image.fromarray(self._background[key])
        draw = ImageDraw.Draw(image, "RGBA")
        pose = pose or world.pose
        x, y = world.cell_xy(pose.cell)
        fx, fy = HEADING_VECTORS[pose.heading]
        reach = world.camera.visibility_distance
        half = math.radians(world.camera.fov_deg) / 2
        corners = [self.pixel(x, y)]
        for side in (-1, 1):
            angle = math.atan2(fy, fx) + side * half
            corners.append(self.pixel(x + reach * math.cos(angle), y + reach * math.sin(angle)))
        draw.polygon(corners, fill=(255, 200, 40, 60), outline=(200, 150, 0, 160))
        px, py = self.pixel(x, y)
        r = ROBOT_RADIUS * self.size / (2 * self.half)
        draw.ellipse((px - r, py - r, px + r, py + r), fill=(32, 96, 192, 255), outline=(255, 255, 255, 255))
        tip = self.pixel(x + fx * ROBOT_RADIUS * 1.6, y + fy * ROBOT_RADIUS * 1.6)
        draw.line((px, py, *tip), fill=(255, 255, 255, 255), width=max(2, int(r / 3)))
        return np.asarray(image)


@functools.cache
def _font() -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=11)
    except (TypeError, ImportError, OSError):
        # Pillow before 10.1, or built without FreeType, only has its fixed bitmap font.
        return ImageFont.load_default()


def caption(image: np.ndarray, lines: Sequence[str], *, alert: bool = False) -> np.ndarray:
    """Add a caption strip of up to two text lines under an image.

    Args:
        image: An (H, W, 3) uint8 image.
        lines: Text lines, such as the action and the reward.
        alert: Draw the strip in red, as for a failed action.

    Returns:
        An (H + CAPTION_HEIGHT, W, 3) uint8 image.
    """
    height, width = image.shape[:2]
    canvas = Image.new("RGB", (width, height + CAPTION_HEIGHT), (150, 30, 30) if alert else (25, 25, 25))
    canvas.paste(Image.fromarray(image), (0, 0))
    draw = ImageDraw.Draw(canvas)
    for k, line in enumerate(lines[:2]):
        draw.text((5, height + 2 + 13 * k), line, fill=(255, 255, 255), font=_font())
    return np.asarray(canvas)


class FrameRenderer:
    """Composes episode frames: camera view, optional top-down view beside it, and a caption.

    Args:
        world: The world to render.
        top_down: Put a top-down view to the right of the camera view.
        camera_size: (width, height) of the camera view.
    """

    def __init__(self, world: KitchenWorld, *, top_down: bool = True,
                 camera_size: tuple[int, int] = CAMERA_SIZE) -> None:
        self.world = world
        self.camera_size = camera_size
        self.top = TopDownView(world, camera_size[1]) if top_down else None

    def frame(self, lines: Sequence[str], *, alert: bool = False) -> np.ndarray:
        """Render the world as it is now, captioned.

        Args:
            lines: Caption lines.
            alert: Colour the caption as a failure.

        Returns:
            An (H, W, 3) uint8 frame.
        """
        image = camera_frame(self.world, self.camera_size)
        if self.top is not None:
            image = np.concatenate([image, self.top.frame()], axis=1)
        return caption(image, lines, alert=alert)


def encode_gif(frames: Sequence[np.ndarray], fps: float = 4.0, hold: float = END_HOLD) -> bytes:
    """Encode frames as a looping GIF whose last frame stays up for ``hold`` seconds.

    Each frame gets its own 256-colour palette from Pillow's fast octree quantiser, without
    dithering: the flat-shaded renders need no dithering, and this is several times faster than
    the default median-cut quantiser. The hold is the last frame's own duration, so the file has
    one frame per state.

    Args:
        frames: Equal-sized (H, W, 3) uint8 frames.
        fps: Frames per second.
        hold: Seconds the last frame is shown; one frame's time if that is longer.

    Returns:
        The GIF bytes.

    Raises:
        ValueError: Without frames.
    """
    if not len(frames):
        raise ValueError("a video needs at least one frame")
    images = [Image.fromarray(np.ascontiguousarray(f)).quantize(256, method=Image.Quantize.FASTOCTREE,
                                                                dither=Image.Dither.NONE) for f in frames]
    step = round(1000 / fps)
    durations = [step] * (len(images) - 1) + [max(step, round(1000 * hold))]
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0)
    return buffer.getvalue()


def write_video(path: str | os.PathLike[str], frames: Sequence[np.ndarray], *, fps: float = 4.0,
                hold: float = END_HOLD, overwrite: bool = False) -> Path:
    """Write frames as a GIF, or as an MP4 when the optional ``video`` extra is installed.

    Either way the last frame stays up for ``hold`` seconds. A GIF gives that frame a longer
    duration; an MP4 has one frame rate, so it repeats the frame, and holds ``round(hold * fps) - 1``
    more frames than it was given.

    Args:
        path: A ``.gif`` or ``.mp4`` file.
        frames: Equal-sized (H, W, 3) uint8 frames.
        fps: Frames per second.
        hold: Seconds the last frame is shown; one frame's time if that is longer.
        overwrite: Whether an existing file may be replaced.

    Returns:
        The path written.

    Raises:
        ValueError: For another extension, MP4 without imageio-ffmpeg, or no frames.
        FileExistsError: If the file exists and ``overwrite`` is false.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    check_video_path(path)
    if not overwrite and path.exists():
        raise FileExistsError(f"{path} exists (pass --overwrite to replace it)")
    if suffix == ".gif":
        return write_bytes_atomically(path, encode_gif(frames, fps, hold))
    if not len(frames):
        raise ValueError("a video needs at least one frame")
    # Imported here to defer imageio, which only videos need.
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mp4", dir=path.parent)
    os.close(fd)
    try:
        # H.264 wants even sides; macro_block_size=1 keeps odd-sized frames from being rescaled.
        with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=1,
                                pixelformat="yuv420p") as writer:
            for frame in [*frames, *[frames[-1]] * (max(1, round(hold * fps)) - 1)]:
                writer.append_data(_even(frame))
        ordinary_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _even(frame: np.ndarray) -> np.ndarray:
    height, width = frame.shape[:2]
    return frame[: height - height % 2, : width - width % 2]


def check_video_path(path: str | os.PathLike[str]) -> None:
    """Check, before any work is done, that a video can be written to this path.

    Args:
        path: The intended ``.gif`` or ``.mp4`` file.

    Raises:
        ValueError: For another extension, or for MP4 without the optional imageio-ffmpeg package.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{path}: --video must end in .gif or .mp4")
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise ValueError(f"{path}: MP4 needs the optional extra: pip install 'kitchen-sim[video]' "
                         "(imageio-ffmpeg); or write a .gif")
