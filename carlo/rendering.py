"""Drawing CARLO worlds with matplotlib, in the course's look.

`WorldRenderer` draws a world either in a window (mode "human") or into HxWx3 uint8
frames (mode "rgb_array", no display needed). The map is drawn at `world.ppm` pixels per
metre with y up. Static entities (paintings, buildings) are drawn once into a cached
background; each frame only restores it and draws the moving entities and the text, so
a frame costs a few milliseconds.

A window keeps only matplotlib's quit and full-screen keys, so that the arrows can drive
(carlo.keyboard listens to them). However the window goes (q, its close button, or
another X client destroying it), the renderer turns `closed` and the program goes on
and exits cleanly.

matplotlib is imported inside the functions, so `import carlo` stays light; frames and
animations use the Agg canvas directly and never touch pyplot or a GUI toolkit.
"""
from __future__ import annotations

import os
import re
import sys
import time

import numpy as np

from .files import write_atomically

DPI = 100  # figure inches * DPI = pixels; any value works, 100 keeps the sizes readable

# The course drew with Tk, whose colour names are X11's. The ones CARLO uses that
# matplotlib does not know, or knows with another value (X11 green is #00ff00).
X11_COLORS = {
    "lightsalmon3": "#cd8162",
    "green": "#00ff00",
    "gray": "#bebebe",
    "grey": "#bebebe",
    "maroon": "#b03060",
    "purple": "#a020f0",
}
_X11_GRAY = re.compile(r"gr[ae]y(\d{1,3})")

# Drawing order: paintings under buildings under moving entities under the text.
PAINTING_ZORDER, BUILDING_ZORDER, DYNAMIC_ZORDER, TEXT_ZORDER = 1, 2, 3, 4
BACKGROUND_COLOR = "gray80"
# Light text on a dark, half-transparent box: readable over buildings and road alike.
TEXT_COLOR = "ghost white"
TEXT_BOX = dict(boxstyle="round,pad=0.3", facecolor="black", alpha=0.55, linewidth=0)
TEXT_FONT_SIZE = 11


ARROW_KEYS = ("left", "right", "up", "down")
# matplotlib's own key bindings that still act on a driving window: closing it and
# full screen. The others (log scales, grids, pan/zoom, and the arrows' back/forward)
# would change or move the map.
KEPT_DEFAULT_KEYMAPS = ("keymap.quit", "keymap.quit_all", "keymap.fullscreen")


class NoDisplayError(RuntimeError):
    """A window was asked for where none can be opened."""


NO_DISPLAY_MESSAGE = ("no display to open a window on: set DISPLAY, or run the command "
                      "under `xvfb-run -a` (a display no one sees)")


def x11_color(name: str):
    """A colour name as Tk understood it (X11: 'gray26', 'LightSalmon3', 'ghost white')
    turned into something matplotlib draws."""
    from matplotlib.colors import is_color_like

    key = name.replace(" ", "").lower()
    if key in X11_COLORS:
        return X11_COLORS[key]
    gray = _X11_GRAY.fullmatch(key)
    if gray and int(gray.group(1)) <= 100:
        level = round(int(gray.group(1)) * 255 / 100)
        return f"#{level:02x}{level:02x}{level:02x}"
    if is_color_like(key):
        return key
    if is_color_like(name):
        return name
    raise ValueError(f"unknown colour {name!r}: use an X11 name (e.g. 'gray26', 'LightSalmon3', "
                     "'ghost white') or any matplotlib colour")


def _gui_backend_configured() -> str | None:
    """The interactive backend the user chose (MPLBACKEND or matplotlibrc), if any."""
    import matplotlib

    # Reading rcParams["backend"] would resolve the automatic choice (and import a GUI).
    read_backend = getattr(matplotlib.rcParams, "_get_backend_or_none",
                           lambda: dict.get(matplotlib.rcParams, "backend"))
    chosen = os.environ.get("MPLBACKEND") or read_backend()
    if not isinstance(chosen, str) or not _is_interactive_backend(chosen):
        return None
    return chosen


def _is_interactive_backend(name: str) -> bool:
    if name.startswith("module://"):
        return "inline" not in name  # a third-party GUI backend, not Jupyter's inline one
    try:
        from matplotlib.backends import BackendFilter, backend_registry
        return name.lower() in backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    except ImportError:  # matplotlib < 3.9
        from matplotlib import rcsetup
        return name.lower() in {b.lower() for b in rcsetup.interactive_bk}


def display_available() -> bool:
    """Whether a matplotlib window can be opened here.

    On Linux this needs DISPLAY or WAYLAND_DISPLAY, and a GUI backend: the configured
    one, or else Tk, which is tried by connecting to the display once.
    """
    if sys.platform in ("darwin", "win32"):  # native window systems, no DISPLAY variable
        return True
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    configured = _gui_backend_configured()
    if configured is not None and not configured.lower().startswith("tk"):
        return True  # Qt, GTK, wx...: trust the user's choice
    try:
        import tkinter
    except ImportError:
        return False
    try:
        root = tkinter.Tk()
    except tkinter.TclError:
        return False
    root.withdraw()
    root.destroy()
    return True


def base_key(key: str | None) -> str | None:
    """'shift+up' -> 'up': the key without its modifiers."""
    if not key:
        return key
    return key.rsplit("+", 1)[-1] if len(key) > 1 else key


def reserve_keys_for_driving(figure):
    """Keep matplotlib's default key bindings on `figure` from acting on the arrows (or
    any key other than quit and full screen), so that arrows drive instead of panning.

    Works per figure (the global rcParams keymaps are left alone); safe to call twice.
    """
    if getattr(figure, "_carlo_keys_reserved", False):
        return
    figure._carlo_keys_reserved = True
    canvas = figure.canvas
    manager = getattr(canvas, "manager", None)
    handler_id = getattr(manager, "key_press_handler_id", None)
    if handler_id is None:  # a bare canvas (Agg) has no default bindings
        return
    from matplotlib import backend_bases, rcParams

    canvas.mpl_disconnect(handler_id)

    def handle_view_keys(event):
        if event.key is None or base_key(event.key) in ARROW_KEYS:
            return
        kept = {key for name in KEPT_DEFAULT_KEYMAPS for key in rcParams.get(name, [])}
        if event.key in kept:
            backend_bases.key_press_handler(event)

    manager.key_press_handler_id = canvas.mpl_connect("key_press_event", handle_view_keys)


def _open_window_figure(width_px: int, height_px: int, title: str):
    """A pyplot figure in a GUI window, or NoDisplayError with a one-line reason."""
    if not display_available():
        raise NoDisplayError(NO_DISPLAY_MESSAGE)
    import matplotlib
    import matplotlib.pyplot as plt

    if not _is_interactive_backend(plt.get_backend()):
        try:
            plt.switch_backend(_gui_backend_configured() or "TkAgg")
        except ImportError as err:
            raise NoDisplayError(f"no GUI toolkit for matplotlib ({err}): install tkinter "
                                 "(Debian: python3-tk)") from None
    try:
        with matplotlib.rc_context({"toolbar": "None"}):  # a game view, like the course's
            figure = plt.figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI)
    except Exception as err:  # e.g. Tk's TclError "couldn't connect to display"
        raise NoDisplayError(f"cannot open a window ({str(err).splitlines()[0]}): "
                             + NO_DISPLAY_MESSAGE) from None
    if figure.canvas.manager is not None:
        figure.canvas.manager.set_window_title(title)
        _survive_destruction_from_outside(figure.canvas.manager)
    return figure


def _survive_destruction_from_outside(manager):
    """Let a Tk window be destroyed by another X client (`xdotool windowclose`, a window
    manager's kill) without Xlib ending the process.

    Until Tk has read the window's DestroyNotify, it may still draw to the window or
    unmap it; the server answers with a BadWindow, BadDrawable or (for the pixmap it then
    failed to make) BadPixmap error, and Xlib's default handler prints "X Error of failed
    request" and exits with status 1. Those errors are ignored (the window is gone; nothing
    drawn to it matters), every other goes to the handler that was there before."""
    window = getattr(manager, "window", None)
    if type(window).__module__ == "tkinter" and window.tk.call("tk", "windowingsystem") == "x11":
        _ignore_errors_of_destroyed_windows()


_X_ERROR_HANDLER = None  # kept alive: Xlib calls it for as long as the process runs
_ERRORS_OF_A_DESTROYED_WINDOW = (3, 4, 9)  # X.h's BadWindow, BadPixmap, BadDrawable


def _ignore_errors_of_destroyed_windows():
    global _X_ERROR_HANDLER
    if _X_ERROR_HANDLER is not None:
        return
    import ctypes
    import ctypes.util

    try:  # the libX11 that Tk is linked with: one copy per process
        xlib = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
    except OSError:
        return

    class XErrorEvent(ctypes.Structure):  # Xlib.h's, up to the field read here
        _fields_ = [("type", ctypes.c_int), ("display", ctypes.c_void_p),
                    ("resourceid", ctypes.c_ulong), ("serial", ctypes.c_ulong),
                    ("error_code", ctypes.c_ubyte), ("request_code", ctypes.c_ubyte),
                    ("minor_code", ctypes.c_ubyte)]

    handler_type = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(XErrorEvent))
    xlib.XSetErrorHandler.argtypes = [handler_type]
    xlib.XSetErrorHandler.restype = ctypes.c_void_p
    previous = None

    def handle(display, event):
        if event.contents.error_code in _ERRORS_OF_A_DESTROYED_WINDOW or previous is None:
            return 0
        return previous(display, event)

    _X_ERROR_HANDLER = handler_type(handle)
    address = xlib.XSetErrorHandler(_X_ERROR_HANDLER)
    previous = handler_type(address) if address else None


def _forget_destroyed_window(figure):
    """Take `figure` out of pyplot's open figures if its window went without pyplot.

    Closing through pyplot (q, the title bar's button, plt.close) unregisters the figure
    before its window goes. A window destroyed from outside leaves it registered, and
    pyplot's exit hook then destroys it again: Tk, its application gone, prints a
    `TclError: can't invoke "destroy" command` traceback."""
    from matplotlib._pylab_helpers import Gcf  # pyplot's own registry; no public way

    manager = figure.canvas.manager
    if manager is not None and Gcf.figs.get(manager.num) is manager:
        del Gcf.figs[manager.num]


class WorldRenderer:
    """Draws a CARLO `World` in a window ("human") or into frames ("rgb_array").

    `write(text)` sets the overlay text (None clears it), `draw()` updates the window and
    processes its events, `idle()` only processes them (the picture has not changed),
    `frame()` returns the current picture as an HxWx3 uint8 array, and `figure` is the
    matplotlib Figure (connect key events to it).
    In "human" mode `draw()` also paces the display to `fps` frames per second.
    """

    MODES = ("human", "rgb_array")

    def __init__(self, world, mode: str = "human", fps: float = 20, title: str = "CARLO"):
        if mode not in self.MODES:
            raise ValueError(f"unknown render mode {mode!r}: choose one of {', '.join(self.MODES)}")
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps!r}")
        self.mode, self.fps = mode, float(fps)
        self.closed = False
        self._text = None
        self._last_draw = None
        self._background = None
        width_px, height_px = self._pixel_size(world)
        if mode == "human":
            self.figure = _open_window_figure(width_px, height_px, title)
            reserve_keys_for_driving(self.figure)
            self.figure.canvas.mpl_connect("close_event", self._on_close)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.figure = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI)
            FigureCanvasAgg(self.figure)
        self.figure.canvas.mpl_connect("draw_event", self._on_draw)
        self.axes = self.figure.add_axes((0, 0, 1, 1))
        self.axes.set_axis_off()
        self.figure.set_facecolor(x11_color(BACKGROUND_COLOR))
        self._text_artist = self.axes.text(
            0.015, 0.985, "", transform=self.axes.transAxes, ha="left", va="top",
            fontsize=TEXT_FONT_SIZE, color=x11_color(TEXT_COLOR), bbox=TEXT_BOX,
            zorder=TEXT_ZORDER, animated=True)
        self._static_artists, self._dynamic = [], []
        self.set_world(world)
        if mode == "human":
            self.figure.show()
            self.figure.canvas.draw()
            self.figure.canvas.flush_events()

    @staticmethod
    def _pixel_size(world) -> tuple[int, int]:
        return round(world.width * world.ppm), round(world.height * world.ppm)

    # ---- the scene ----------------------------------------------------------------
    def set_world(self, world):
        """Draw `world` from now on (a new episode): its static entities are drawn anew."""
        for artist in self._static_artists + [artist for _, artist in self._dynamic]:
            artist.remove()
        self.world = world
        width_px, height_px = self._pixel_size(world)
        if tuple(round(v) for v in self.figure.get_size_inches() * DPI) != (width_px, height_px):
            self.figure.set_size_inches(width_px / DPI, height_px / DPI,
                                        forward=self.mode == "human" and not self.closed)
        self.axes.set_xlim(0, world.width)
        self.axes.set_ylim(0, world.height)
        self._static_artists = [self._add_patch(entity, animated=False)
                                for entity in world.static_agents]
        self._dynamic = [(entity, self._add_patch(entity, animated=True))
                         for entity in world.dynamic_agents]
        self._background = None
        if self.mode == "human" and not self.closed:
            self.figure.canvas.draw_idle()

    def _add_patch(self, entity, animated: bool):
        from matplotlib import patches

        from .entities import CircleEntity, RectangleEntity, RingEntity

        if animated:
            zorder = DYNAMIC_ZORDER
        else:
            zorder = BUILDING_ZORDER if entity.collidable else PAINTING_ZORDER
        style = dict(facecolor=x11_color(entity.color), edgecolor="none", linewidth=0,
                     zorder=zorder, animated=animated)
        if isinstance(entity, RectangleEntity):
            patch = patches.Polygon(self._corners(entity), closed=True, **style)
        elif isinstance(entity, CircleEntity):
            patch = patches.Circle((entity.center.x, entity.center.y), entity.radius, **style)
        elif isinstance(entity, RingEntity):
            patch = patches.Annulus((entity.center.x, entity.center.y), entity.outer_radius,
                                    entity.outer_radius - entity.inner_radius, **style)
        else:
            raise TypeError(f"cannot draw a {type(entity).__name__}: expected a rectangle, "
                            "circle or ring entity")
        self.axes.add_patch(patch)
        return patch

    @staticmethod
    def _corners(entity) -> np.ndarray:
        return np.array([[corner.x, corner.y] for corner in entity.corners])

    def _update_dynamic(self):
        from .entities import CircleEntity, RingEntity

        for entity, patch in self._dynamic:
            if isinstance(entity, (CircleEntity, RingEntity)):
                patch.set_center((entity.center.x, entity.center.y))
            else:
                patch.set_xy(self._corners(entity))
        self._text_artist.set_text(self._text or "")
        self._text_artist.set_visible(bool(self._text))

    def write(self, text: str | None):
        """Show `text` at the top left of the picture (None or '' removes it)."""
        self._text = None if text is None else str(text)

    # ---- pictures -----------------------------------------------------------------
    def _on_draw(self, event):
        """After a full draw (first frame, resize, new world): keep the static picture."""
        canvas = self.figure.canvas
        self._background = canvas.copy_from_bbox(self.figure.bbox)
        self._draw_animated()

    def _draw_animated(self):
        self._update_dynamic()
        for _, patch in self._dynamic:
            self.axes.draw_artist(patch)
        self.axes.draw_artist(self._text_artist)

    def _render(self):
        """Bring the Agg buffer up to date: the cached static picture plus what moves."""
        canvas = self.figure.canvas
        if self._background is None:
            canvas.draw()  # draws the static artists and, through _on_draw, the rest
        else:
            canvas.restore_region(self._background)
            self._draw_animated()

    def frame(self) -> np.ndarray:
        """The current picture as an (H, W, 3) uint8 array: H = height * ppm, W = width * ppm
        (in a window, Tk may scale these to the screen's dpi)."""
        if self.closed:
            raise RuntimeError("the renderer's window was closed")
        self._render()
        return np.asarray(self.figure.canvas.buffer_rgba())[:, :, :3].copy()

    def draw(self) -> bool:
        """Update the picture. In a window, show it, process its events (keys) and wait
        so that frames come at most `fps` per second. Returns False once the window has
        been closed."""
        if self.closed:
            return False
        self._render()
        if self.mode == "human":
            self.figure.canvas.blit(self.figure.bbox)
        return self._answer_events()

    def idle(self) -> bool:
        """One frame of a picture that has not changed: process the window's events and
        wait out the frame, without drawing anew (a quarter of a core at 20 frames per
        second, saved while nothing moves). Returns False once the window has been
        closed."""
        if self.closed:
            return False
        return self._answer_events()

    def _answer_events(self) -> bool:
        """In a window, process its events and wait out the frame; False once it closed."""
        if self.mode == "human":
            self.figure.canvas.flush_events()
            self._wait_for_next_frame()
        return not self.closed

    def _wait_for_next_frame(self):
        """Sleep out the rest of 1/fps, still answering the window's events."""
        period = 1.0 / self.fps
        now = time.perf_counter()
        deadline = now + period if self._last_draw is None else self._last_draw + period
        while not self.closed and (remaining := deadline - time.perf_counter()) > 0:
            time.sleep(min(remaining, 0.005))
            self.figure.canvas.flush_events()
        # If drawing fell behind, do not try to catch up with a burst of frames.
        self._last_draw = max(deadline, time.perf_counter() - period)

    def _on_close(self, event):
        self.closed = True
        _forget_destroyed_window(self.figure)

    def close(self):
        """Close the window (if any) and free the figure. Safe to call twice."""
        if self.mode == "human" and not self.closed:
            import matplotlib.pyplot as plt

            self.closed = True
            plt.close(self.figure)
        self.closed = True


def save_animation(frames, path: str, fps: float = 20) -> str:
    """Save a sequence of (H, W, 3) uint8 frames as an animated GIF at `path`.

    Uses Pillow, which matplotlib depends on. Every frame is mapped onto one palette
    taken from a sample of the frames (the scenes have few colours): about ten times
    faster than matplotlib's PillowWriter, which quantizes every frame anew. The
    file is written next to `path` under a temporary name and moved into place, so a
    reader never sees half a GIF. Returns `path`.
    """
    from PIL import Image

    frames = list(frames)
    if not frames:
        raise ValueError(f"no frames to save to {path!r}")
    first = np.asarray(frames[0])
    if first.ndim != 3 or first.shape[2] != 3 or first.dtype != np.uint8:
        raise ValueError(f"frames must be (H, W, 3) uint8 arrays, got {first.dtype} {first.shape}")
    if not str(path).lower().endswith(".gif"):
        raise ValueError(f"animation path {path!r} must end in .gif")
    for index, frame in enumerate(frames):
        frame = np.asarray(frame)
        if frame.shape != first.shape or frame.dtype != np.uint8:
            raise ValueError(f"frame {index} is {frame.dtype} {frame.shape}, the first is "
                             f"uint8 {first.shape}: all frames must match")
    sample = np.concatenate([np.asarray(frames[i]) for i in
                             sorted({0, len(frames) // 2, len(frames) - 1})], axis=0)
    palette = Image.fromarray(sample).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(np.asarray(frame)).quantize(palette=palette, dither=Image.Dither.NONE)
              for frame in frames]

    def write(temporary):
        images[0].save(temporary, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0)

    return write_atomically(path, write, ".tmp.gif")
