"""The walk in a browser: a Meshcat viewer bound to 127.0.0.1, and standalone HTML animations.

The walker's visual geometry is read from its URDF by Pinocchio
(``buildGeomFromUrdf``) and loaded into Meshcat by Pinocchio's
``MeshcatVisualizer``; the poses are set here because the walker's model
always puts its first URDF leg on the ground, while on every other step the
physical legs have swapped roles. Each leg therefore keeps its own colour:
a segment is drawn where the model's segment of the *same role* is, moved
from its zero-configuration pose (where both legs coincide).

World x accumulates across impacts (``SimResult.x_offset``), so the walker
progresses along the ground.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import subprocess
import sys
import time
from pathlib import Path

import meshcat
import meshcat.animation
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from kneewalker.walker import coordinates
from kneewalker.walker.biped import Biped
from kneewalker.walker.errors import WalkerError
from kneewalker.walker.files import write_text_atomic
from kneewalker.walker.result import DoubleSupportEvent, SimResult, WalkInfo

HOST = "127.0.0.1"
FPS = 30


class ViewerError(WalkerError, RuntimeError):
    """The viewer could not start (port taken, server died, no browser).

    Example:
        >>> import socket
        >>> from kneewalker.viz import MeshcatViewer
        >>> from kneewalker.walker import Biped
        >>> taken = socket.create_server(("127.0.0.1", 0))  # a port another program listens on
        >>> MeshcatViewer(Biped.default(), port=taken.getsockname()[1])
        Traceback (most recent call last):
        ...
        kneewalker.viz.meshcat_viewer.ViewerError: port ... on 127.0.0.1 is not available (Address already in use)
        >>> taken.close()
    """


def start_local_server(port: int | None = None, timeout: float = 20.0) -> tuple[subprocess.Popen, str, str]:
    """Start :mod:`kneewalker.viz.meshcat_server` (127.0.0.1 only); returns (process, zmq_url, web_url)."""
    args = [sys.executable, "-u", "-m", "kneewalker.viz.meshcat_server", "--parent", str(os.getpid())]
    if port is not None:
        args += ["--port", str(port)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    urls: dict[str, str] = {}
    t0 = time.monotonic()
    while len(urls) < 2:
        line = proc.stdout.readline().strip()
        if line.startswith("error="):
            proc.wait(5)
            raise ViewerError(line[len("error="):])
        if "=" in line:
            key, value = line.split("=", 1)
            urls[key] = value
        if proc.poll() is not None or time.monotonic() - t0 > timeout:
            proc.kill()
            raise ViewerError(f"the Meshcat server did not start ({proc.stderr.read().strip()[-300:]})")

    def cleanup(p=proc):
        if p.poll() is None:
            p.kill()
            p.wait()

    atexit.register(cleanup)
    return proc, urls["zmq_url"], urls["web_url"]


class MeshcatViewer:
    """Meshcat view of a walker: ``show(q)``, ``animate(result)``, ``save_html(path)``.

    Args:
        biped: the walker (its URDF's visual geometry is shown).
        zmq_url: attach to a running Meshcat server instead of starting one.
        port: web port of the server started here (default: the first free from 7000).
        trail: draw the swing foot's path in animations.

    Example:
        >>> import numpy as np
        >>> from kneewalker.viz import MeshcatViewer
        >>> from kneewalker.walker import Biped
        >>> with MeshcatViewer(Biped.default()) as viewer:  # a Meshcat server on 127.0.0.1, closed at the end
        ...     viewer.show(np.array([0.1, -0.05, 0.3, -0.4]))  # absolute angles, rad
        ...     url, page = viewer.url, viewer.static_html()
        >>> url.startswith("http://127.0.0.1:"), "<html" in page.lower()
        (True, True)
    """

    def __init__(self, biped: Biped, *, zmq_url: str | None = None, port: int | None = None, trail: bool = True):
        self.biped = biped
        self.trail = trail
        self.server = None
        if zmq_url is None:
            self.server, zmq_url, self.web_url = start_local_server(port)
        with contextlib.redirect_stdout(io.StringIO()):
            self.viewer = meshcat.Visualizer(zmq_url=zmq_url)
        if self.server is None:
            self.web_url = self.viewer.url()
        self._model = biped.fixed_model
        self._data = self._model.createData()
        self._float_data = biped.model.createData()  # the viewer's own workspaces
        self._visual = pin.buildGeomFromUrdf(self._model, str(biped.urdf_path), pin.GeometryType.VISUAL,
                                             package_dirs=list(biped.package_dirs) or None)
        self._viz = MeshcatVisualizer(self._model, self._visual, self._visual)
        with contextlib.redirect_stdout(io.StringIO()):  # it prints the URL; we report it ourselves
            self._viz.initViewer(viewer=self.viewer, open=False)
        self._viz.loadViewerModel(rootNodeName="walker")
        self._nodes = [self._viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                       for g in self._visual.geometryObjects]
        # Zero configuration: both legs coincide; remember every segment's and geometry's pose there.
        pin.forwardKinematics(self._model, self._data, np.zeros(self._model.nq))
        self._M0 = [self._data.oMi[j].copy() for j in range(self._model.njoints)]
        self._g0 = [self._M0[g.parentJoint] * g.placement for g in self._visual.geometryObjects]
        self._partner = {0: 3, 1: 2, 2: 1, 3: 0}  # stance shank <-> swing shank, stance thigh <-> swing thigh
        self._root_frame = biped.model.getFrameId(biped.body.link_names[0])
        self._setup_scene()

    def _setup_scene(self) -> None:
        ground = mg.Box([60.0, 0.6, 0.02])
        self.viewer["scene/ground"].set_object(ground, mg.MeshLambertMaterial(color=0xB8B8B8))
        self.viewer["scene/ground"].set_transform(_translation([25.0, 0.0, -0.01]))
        for tick in range(0, 30):  # a mark every metre, to see the walker progress
            self.viewer[f"scene/marks/{tick}"].set_object(mg.Box([0.02, 0.62, 0.021]),
                                                          mg.MeshLambertMaterial(color=0x707070))
            self.viewer[f"scene/marks/{tick}"].set_transform(_translation([float(tick), 0.0, -0.01]))
        self.viewer["/Grid"].set_property("visible", False)
        self.viewer["/Axes"].set_property("visible", False)
        self.viewer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        self.viewer["/Background"].set_property("bottom_color", [0.85, 0.88, 0.92])
        # Side view of the sagittal plane: Meshcat's camera node is y-up, (x, y, z) there is (x, z, -y) here.
        self.viewer["/Cameras/default"].set_transform(np.eye(4))
        self.viewer["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.6, 2.0])
        self.centre(0.0)

    def centre(self, x: float) -> None:
        """Keep world x (m) at the middle of the view, by shifting the scene (the camera stays)."""
        shift = _translation([-x, 0.0, -0.45])
        self.viewer["walker"].set_transform(shift)
        self.viewer["scene"].set_transform(shift)

    def _hip_x(self, q_abs: np.ndarray, x_offset: float) -> float:
        return float(self.biped.points(q_abs, x0=x_offset)["hip"][0])

    @property
    def url(self) -> str:
        """The viewer page (http://127.0.0.1:PORT/static/)."""
        return self.web_url

    # ------------------------------------------------------------------ poses
    def _poses(self, q_abs: np.ndarray, step: int, x_offset: float) -> list[np.ndarray]:
        """World pose (4x4) of every visual geometry for absolute angles q in a step of given parity."""
        biped = self.biped
        q_rel = coordinates.to_relative(np.asarray(q_abs, float), np.zeros(4))[0]
        qf, _ = biped.floating_state(q_rel, None, x_offset)
        pin.framesForwardKinematics(biped.model, self._float_data, qf)
        root = self._float_data.oMf[self._root_frame]
        pin.forwardKinematics(self._model, self._data, qf[3:6])
        swapped = step % 2 == 1
        out = []
        for geom, g0 in zip(self._visual.geometryObjects, self._g0, strict=True):
            segment = self._partner[geom.parentJoint] if swapped else geom.parentJoint
            M = root * self._data.oMi[segment] * self._M0[segment].inverse() * g0
            out.append(M.homogeneous)
        return out

    def show(self, q: np.ndarray, step: int = 0, x_offset: float = 0.0, centre: bool = False) -> None:
        """Display absolute angles q (rad); odd ``step`` means the legs have swapped roles.

        ``x_offset`` (m) places the step frame on the ground; ``centre`` moves the view to the hip.
        """
        for node, pose in zip(self._nodes, self._poses(q, step, x_offset), strict=True):
            self.viewer[node].set_transform(pose)
        if centre:
            self.centre(self._hip_x(q, x_offset))

    def _frames(self, result: SimResult) -> list[int]:
        if len(result.t) == 0:
            raise ViewerError("the result has no samples to animate")
        times = np.arange(result.t[0], result.t[-1] + 1e-9, 1.0 / FPS)
        return sorted(set(np.searchsorted(result.t, times).clip(0, len(result.t) - 1).tolist()))

    def _swing_foot_track(self, result: SimResult, frames: list[int]) -> np.ndarray:
        pts = []
        for i in frames:
            p = self.biped.points(result.q[i], x0=float(result.x_offset[i]))["swing_foot_lowest"]
            pts.append([p[0], -0.12, max(p[1], 0.0) + 0.002])
        return np.array(pts).T

    def animate(self, result: SimResult, *, speed: float = 1.0) -> None:
        """Play a simulated walk in real time (``speed`` x), the camera following the hip."""
        frames = self._frames(result)
        if self.trail:
            self.viewer["scene/trail"].set_object(mg.Line(mg.PointsGeometry(self._swing_foot_track(result, frames)),
                                                          mg.LineBasicMaterial(color=0x303030)))
        t_wall = time.perf_counter()
        for i in frames:
            self.show(result.q[i], int(result.step[i]), float(result.x_offset[i]))
            self.centre(self._hip_x(result.q[i], float(result.x_offset[i])))
            delay = (result.t[i] - result.t[frames[0]]) / speed - (time.perf_counter() - t_wall)
            if delay > 0:
                time.sleep(delay)

    def set_animation(self, result: SimResult) -> None:
        """Load the walk as a Meshcat animation (played by the page, and by saved HTML).

        On a floor with friction, a red strip on the ground marks the stance foot while it slides (the walker
        itself moves with the slip, which ``x_offset`` carries). A walk with double supports has a green strip
        under each foot on the ground: the stance foot's always, the trailing foot's until it lifts off.
        """
        frames = self._frames(result)
        anim = meshcat.animation.Animation(default_framerate=FPS)
        slides = [(s.start, s.end) for s in result.slides]
        if slides:
            self.viewer["scene/slip"].set_object(mg.Box([0.14, 0.64, 0.022]), mg.MeshLambertMaterial(color=0xD03020))
        doubles = [(e.start, e.end) for e in result.double_supports]
        if doubles:  # a green strip under each foot on the ground
            for foot in ("stance", "trailing"):
                self.viewer[f"scene/contact/{foot}"].set_object(mg.Box([0.1, 0.64, 0.022]),
                                                                mg.MeshLambertMaterial(color=0x2E9E4F))
        for k, i in enumerate(frames):
            with anim.at_frame(self.viewer, k) as frame:
                if slides:
                    t = float(result.t[i])
                    sliding = any(start <= t <= end for start, end in slides)
                    contact = self.biped.points(result.q[i], x0=float(result.x_offset[i]))["stance_contact"][0]
                    frame["scene/slip"].set_transform(_translation([contact, 0.0, -0.008 if sliding else -1.0]))
                if doubles:
                    t = float(result.t[i])
                    points = self.biped.points(result.q[i], x0=float(result.x_offset[i]))
                    both = any(start <= t <= end for start, end in doubles)
                    frame["scene/contact/stance"].set_transform(_translation([points["stance_contact"][0], 0.0,
                                                                              -0.008]))
                    frame["scene/contact/trailing"].set_transform(_translation([points["swing_foot_lowest"][0], 0.0,
                                                                                -0.008 if both else -1.0]))
                for node, pose in zip(self._nodes, self._poses(result.q[i], int(result.step[i]),
                                                               float(result.x_offset[i])), strict=True):
                    frame[node].set_transform(pose)
                shift = _translation([-self._hip_x(result.q[i], float(result.x_offset[i])), 0.0, -0.45])
                frame["walker"].set_transform(shift)
                frame["scene"].set_transform(shift)
        if self.trail:
            self.viewer["scene/trail"].set_object(mg.Line(mg.PointsGeometry(self._swing_foot_track(result, frames)),
                                                    mg.LineBasicMaterial(color=0x303030)))
        first = frames[0]
        self.show(result.q[first], int(result.step[first]), float(result.x_offset[first]))
        self.centre(self._hip_x(result.q[first], float(result.x_offset[first])))
        self.viewer.set_animation(anim, play=True, repetitions=1000)

    def save_html(self, path: str | Path, result: SimResult | None = None) -> Path:
        """Write a self-contained HTML page of the scene (and of ``result``'s walk, played on open)."""
        return write_text_atomic(path, self.static_html(result))

    def jupyter_cell(self, height: int = 400):
        """The live viewer as a notebook cell's output (an IPython ``IFrame`` of :attr:`url`, ``height`` px).

        In Jupyter: ``viewer = MeshcatViewer(biped); viewer.set_animation(result); viewer.jupyter_cell()``.
        The page is served from 127.0.0.1, so it shows where the notebook's browser runs on this machine; use
        :meth:`static_html` for a page that works anywhere.
        """
        from IPython.display import IFrame

        return IFrame(self.url, width="100%", height=int(height))

    def static_html(self, result: SimResult | None = None) -> str:
        """The scene (and ``result``'s walk, played on open) as one self-contained HTML page: a notebook can show
        it with ``IPython.display.HTML`` or write it anywhere; :meth:`save_html` writes it to a file."""
        if result is not None:
            self.set_animation(result)
        return self.viewer.static_html()

    def close(self) -> None:
        """Stop the server started by this viewer."""
        if self.server is not None and self.server.poll() is None:
            self.server.kill()
            self.server.wait()
        self.server = None

    def __enter__(self) -> MeshcatViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def write_animation_html(biped: Biped, result: SimResult, path: str | Path) -> Path:
    """A standalone HTML file that plays ``result``'s walk (starts and stops a local server).

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=1)
        >>> page = write_animation_html(biped, result, Path(tempfile.mkdtemp()) / "walk.html")
        >>> page.name, page.stat().st_size > 10_000  # opens in any browser, no server needed
        ('walk.html', True)
    """
    with MeshcatViewer(biped) as viewer:
        return viewer.save_html(path, result)


def gait_result(biped: Biped, gait, steps: int = 3) -> SimResult:
    """A :class:`SimResult`-shaped replay of the planned gait over ``steps`` steps (no simulation); a two-domain
    gait's double supports are listed (``double_supports``), for the viewer to mark both feet on the ground.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> replay = gait_result(biped, optimize_gait(biped), steps=2)  # the plan itself, for the viewer and the plots
        >>> replay.steps_completed, replay.q.shape[1], replay.failure
        (2, 4, None)
    """
    rate = 200.0
    t_step = np.arange(0.0, gait.step_time, 1.0 / rate)
    qs, ts, step_idx, xs = [], [], [], []
    x = 0.0
    for k in range(steps):
        q, _, _ = gait.sample(t_step)
        qs.append(q)
        ts.append(t_step + k * gait.step_time)
        step_idx.append(np.full(len(t_step), k))
        xs.append(np.full(len(t_step), x))
        end = biped.impact(gait.q(gait.step_time), gait.v(gait.step_time))
        x += end.x_shift
    q = np.vstack(qs)
    n = len(q)
    double = getattr(gait, "double_support", None)  # a TwoDomainGait's first domain
    spans = [] if double is None else [DoubleSupportEvent(k * gait.step_time, k * gait.step_time + double.duration, k)
                                       for k in range(steps)]
    return SimResult(np.concatenate(ts), np.concatenate(step_idx), q, np.zeros((n, 4)), np.zeros((n, 4)), q.copy(),
                     np.zeros((n, 2)), np.concatenate(xs), [], steps, steps, None, 0.0, WalkInfo(controller="gait"),
                     double_supports=spans)
