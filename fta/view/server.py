"""A 3-D browser view of a failed arm, served on localhost with viser (the ``[view]`` extra).

The arm is drawn with its visual meshes (or sticks between its joints when it has none) at a
configuration, the failed joint's link in red with a ring about its axis, and the end-effector
positions of sampled configurations as two point clouds: the full workspace and the workspace
left with the lock. With a lock table, a slider over the lock value updates the arm, the locked
workspace and the loss read-out. Scene and options: docs/inputs-and-view.md.
"""

from __future__ import annotations

import contextlib
import io
import math
import socket
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.errors import FtaError, OptionError, TableMismatchError
from fta.kinematics import positions
from fta.locking import LockedArm, lock
from fta.measures.manipulability import manipulability_loss
from fta.robot import Arm, load
from fta.sampling import uniform
from fta.table import LockTable
from fta.view.geometry import stick_pieces, visual_pieces, wxyz

ROOT = "/fta"
ARM = f"{ROOT}/arm"  # one frame per link: ARM/<link>, its geometry below it
STUCK = f"{ROOT}/stuck"  # the ring about the failed joint's axis and its label
FULL = f"{ROOT}/workspace/full"
LOCKED = f"{ROOT}/workspace/locked"
GREY, RED = (205, 210, 218), (226, 61, 40)
FULL_COLOUR, LOCKED_COLOUR = (70, 120, 200), (250, 140, 20)
HOST = "127.0.0.1"


def _viser() -> Any:
    try:
        import viser  # lazy: optional extra [view]
    except ImportError:  # pragma: no cover - depends on the installation
        raise FtaError("fta view needs the viewer: pip install 'fta[view]'") from None
    return viser


def _check_port(port: int) -> None:
    """A one-line error when ``port`` is taken (viser itself would quietly try the next)."""
    if port == 0:
        return
    if not 0 < port < 65536:
        raise OptionError(f"--port {port} is not a port number (1-65535, or 0 for a free one)",
                          option="--port", value=port)
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server will bind
    try:
        probe.bind((HOST, port))
    except OSError:
        raise OptionError(f"port {port} on {HOST} is in use; choose another with --port "
                          "(0 picks a free one)", option="--port", value=port) from None
    finally:
        probe.close()


def _rest_pose(arm: Arm) -> NDArray[np.float64]:
    """Each joint at 0, or mid-range when 0 is outside its limits."""
    lo, hi = arm.limits.T
    return np.where((lo <= 0) & (0 <= hi), 0.0, 0.5 * (lo + hi))


class ArmView:
    """A running view: the viser server, the arm, its lock. Stop it with :meth:`stop`, by
    leaving a ``with`` block, or let ``timeout`` do it.

    Attributes:
        arm: the arm drawn.
        locked: the locked arm (``None`` when nothing is locked).
        table: the lock table driving the slider, if any.
        server: the ``viser.ViserServer`` (for anything this class does not offer).
        url: where a browser finds the view.
        notes: what could not be drawn as described (missing meshes, ...).
    """

    def __init__(self, arm: Arm, locked: LockedArm | None, table: LockTable | None,
                 pose: NDArray[np.float64], port: int, samples: int, seed: int,
                 package_dirs: Mapping[str, str | Path] | None) -> None:
        viser = _viser()
        self.arm, self.locked, self.table = arm, locked, table
        self.notes: list[str] = []
        self._seed = seed
        self._theta = pose.copy()
        self._data = arm.model.createData()
        self._stopped = threading.Event()
        self._stopping = threading.Lock()
        self._timer: threading.Timer | None = None
        self._samples = uniform(arm.limits, samples, seed)  # (samples, n)
        # the model may be in its plane's frame (a planar arm outside xy): draw in the world's
        self._to_world = None if arm.rotation is None else pin.SE3(arm.rotation.T, np.zeros(3))
        full = arm.to_world(positions(arm, self._samples))
        self._centre = 0.5 * (full.min(axis=0) + full.max(axis=0))
        self._reach = max(float(np.linalg.norm(full - self._centre, axis=1).max()), 0.1)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner; fta prints the URL
            self.server = viser.ViserServer(host=HOST, port=port, verbose=False)
        if port and self.server.get_port() != port:  # taken between the probe and the bind
            self.stop()
            _check_port(port)
        self.port = int(self.server.get_port())
        self.url = f"http://{HOST}:{self.port}/"
        scene = self.server.scene
        scene.set_up_direction("+z")
        # no HDRI: its fade-in never finishes under software WebGL (headless, old GPUs)
        scene.configure_environment_map(hdri=None)
        scene.add_light_hemisphere(f"{ROOT}/sky", sky_color=(255, 255, 255),
                                   ground_color=(120, 120, 130), intensity=1.6)
        scene.add_grid(f"{ROOT}/ground", width=2.0 * self._reach, height=2.0 * self._reach,
                       cell_size=0.1, section_size=0.5, cell_color=(225, 228, 232),
                       section_color=(190, 194, 200))
        self._links = self._draw_arm(package_dirs)
        direction = np.array([1.6, -1.9, 1.0]) / np.linalg.norm([1.6, -1.9, 1.0])
        self.server.initial_camera.look_at = tuple(self._centre)
        self.server.initial_camera.position = tuple(self._centre + 1.5 * self._reach * direction)
        # the near half of each cloud hides the arm: keep the points behind a vertical plane
        # through the base, facing the initial camera (a checkbox shows them all)
        self._facing = direction[:2]
        self._cut = not arm.is_planar
        self._full = full.astype(np.float32)
        self._ring: Any = None
        if locked is not None:
            self._ring = self._draw_ring()
        self._clouds()
        self._gui()
        self._place()

    # ------------------------------------------------------------------ drawing

    def _draw_arm(self, package_dirs: Mapping[str, str | Path] | None) -> dict[str, int]:
        """Link frames ARM/<link> (name -> Pinocchio frame id, or -joint id for sticks);
        each link's pieces fixed below it, red when the failed joint moves them."""
        try:
            pieces = visual_pieces(self.arm, package_dirs)
        except (FtaError, RuntimeError, ValueError) as exc:  # Pinocchio and mesh loaders
            self.notes.append(f"links drawn as sticks: {str(exc).splitlines()[0]}")
            pieces = []
        if not pieces:
            pieces = stick_pieces(self.arm, 0.025 * self._reach)
        red = {self.arm.joints[i].id for i in (self.locked.passive if self.locked else ())}
        links: dict[str, int] = {}
        for piece in pieces:
            name = f"{ARM}/{piece.link}"
            if piece.link not in links:
                links[piece.link] = piece.frame
                self.server.scene.add_frame(name, show_axes=False)
            self.server.scene.add_mesh_simple(
                f"{name}/{piece.name}", piece.vertices, piece.faces,
                color=RED if piece.joint in red else GREY,
                position=piece.placement.translation, wxyz=wxyz(piece.placement))
        return links

    def _draw_ring(self) -> Any:
        import trimesh  # lazy: a yourdfpy dependency, needed only for drawing

        assert self.locked is not None
        ring = trimesh.creation.torus(major_radius=0.09 * self._reach,
                                      minor_radius=0.012 * self._reach)
        self.server.scene.add_frame(STUCK, show_axes=False)
        self.server.scene.add_mesh_simple(f"{STUCK}/ring", ring.vertices, ring.faces, color=RED)
        self.server.scene.add_label(f"{STUCK}/label", text=self._stuck_text(),
                                    position=(0.0, 0.0, 0.16 * self._reach))
        return ring

    # ------------------------------------------------------------------ state

    def _stuck_text(self) -> str:
        assert self.locked is not None
        return "; ".join(f"{name} stuck at {value:+.3f} ({math.degrees(value):+.1f} deg)"
                         for name, value in self.locked.lock.items())

    def _kept(self, points: NDArray[np.float32]) -> NDArray[np.float32]:
        if not self._cut:
            return points
        base = self.arm.model.jointPlacements[self.arm.joints[0].id].translation
        return points[(points[:, :2] - base[:2]) @ self._facing <= 0]

    def _clouds(self) -> None:
        """(Re)draw the full and locked workspace point clouds."""
        scene, size = self.server.scene, 0.005 * self._reach
        scene.add_point_cloud(FULL, points=self._kept(self._full), colors=FULL_COLOUR,
                              point_size=0.8 * size, point_shape="circle")
        if self.locked is not None:
            scene.add_point_cloud(LOCKED, points=self._kept(self._locked_points()),
                                  colors=LOCKED_COLOUR, point_size=size, point_shape="circle")

    def _locked_points(self) -> NDArray[np.float32]:
        assert self.locked is not None
        theta = self._samples.copy()
        theta[:, list(self.locked.passive)] = self.locked.values
        return self.arm.to_world(positions(self.arm, theta)).astype(np.float32)

    def _place(self) -> None:
        """Move every link frame (and the ring) to the current configuration."""
        model, data = self.arm.model, self._data
        theta = self._theta.copy()
        if self.locked is not None:
            theta[list(self.locked.passive)] = self.locked.values
        q = self.arm.configuration(theta[None])[0]
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        handles = self.server.scene._handle_from_node_name
        for link, fid in self._links.items():
            M = self._world(data.oMf[fid] if fid >= 0 else data.oMi[-fid])
            handles[f"{ARM}/{link}"].position = M.translation
            handles[f"{ARM}/{link}"].wxyz = wxyz(M)
        if self._ring is not None and self.locked is not None:
            joint = self.arm.joints[self.locked.passive[0]]
            M = self._world(data.oMi[joint.id])
            J = pin.computeJointJacobian(model, data, q, joint.id)  # LOCAL: axis in the joint
            axis = J[3:, joint.idx_v] if joint.kind != "prismatic" else J[:3, joint.idx_v]
            ring = pin.SE3(M.rotation @ pin.Quaternion.FromTwoVectors(
                np.array([0.0, 0, 1]), axis).matrix(), np.zeros(3))
            handles[STUCK].position = M.translation  # upright, so the label stays above
            handles[f"{STUCK}/ring"].wxyz = wxyz(ring)

    def _world(self, placement: pin.SE3) -> pin.SE3:
        """A placement of the model (the arm frame) in world coordinates."""
        return placement if self._to_world is None else self._to_world * placement

    def readout(self) -> str:
        """The loss read-out shown in the panel (markdown)."""
        if self.locked is None:
            return "No joint locked: `--lock J=V` marks a failed joint."
        lines = [f"**{self._stuck_text()}**", ""]
        joint = self.arm.joint_names[self.locked.passive[0]]
        if self.table is None or joint not in self.table.joints:
            quick = manipulability_loss(self.locked, samples=2000, seed=self._seed)
            lines += [f"manipulability loss {quick.loss:.3f} ± {quick.stderr:.3f} "
                      f"({quick.task}, 2000 samples)", "",
                      "Every measure over every lock: `fta table ROBOT --out DIR`, "
                      "then `--table DIR`."]
            return "\n".join(lines)
        lines += ["| measure | loss | best lock |", "|---|---|---|"]
        value = self.locked.values[0]
        for measure, hit in self.table.lookup(joint, value).items():
            best = self.table.best(joint, measure)
            lines.append(f"| {measure} | {hit.loss:.3f} ± {hit.stderr:.3f} | "
                         f"{best['value']:+.3f} (loss {best['loss']:.3f}) |")
        return "\n".join(lines)

    def set_lock(self, value: float) -> None:
        """Move the (first) failed joint to ``value``: arm, ring, locked workspace, read-out."""
        if self.locked is None:
            raise FtaError("no joint is locked in this view")
        values = dict(self.locked.lock)
        values[self.arm.joint_names[self.locked.passive[0]]] = float(value)
        self.locked = lock(self.arm, values)
        self._place()
        self._clouds()
        self.server.scene.add_label(f"{STUCK}/label", text=self._stuck_text(),
                                    position=(0.0, 0.0, 0.16 * self._reach))
        self._readout.content = self.readout()

    def _gui(self) -> None:
        gui = self.server.gui
        gui.add_markdown(f"### fta view: {self.arm.name}")
        self._readout = gui.add_markdown(self.readout())
        if self.locked is not None and self.table is not None:
            joint = self.arm.joints[self.locked.passive[0]]
            if joint.name in self.table.joints:
                grid = self.table.frame[self.table.frame["joint"] == joint.name]["value"]
                step = float(np.diff(grid.to_numpy()).min()) if len(grid) > 1 else 0.01
                slider = gui.add_slider(f"lock {joint.name} ({joint.unit})", min=joint.lower,
                                        max=joint.upper, step=step / 4,
                                        initial_value=self.locked.values[0])
                slider.on_update(lambda _: self.set_lock(slider.value))
        cut = gui.add_checkbox("cut away the near half", initial_value=self._cut)
        cut.on_update(lambda _: self._set_cut(cut.value))
        for label, name in (("full workspace (blue)", FULL), ("with the lock (orange)", LOCKED)):
            if name in self.server.scene._handle_from_node_name:
                box = gui.add_checkbox(label, initial_value=True)
                box.on_update(lambda _, b=box, n=name: setattr(
                    self.server.scene._handle_from_node_name[n], "visible", b.value))
        with gui.add_folder("pose", expand_by_default=False):
            active = self.locked.active if self.locked else range(self.arm.n)
            for i in active:
                j = self.arm.joints[i]
                s = gui.add_slider(j.name, min=j.lower, max=j.upper, step=0.01,
                                   initial_value=float(self._theta[i]))
                s.on_update(lambda _, i=i, s=s: self._pose(i, s.value))

    def _set_cut(self, cut: bool) -> None:
        self._cut = cut
        self._clouds()

    def _pose(self, i: int, value: float) -> None:
        self._theta[i] = value
        self._place()

    # ------------------------------------------------------------------ life cycle

    def nodes(self) -> tuple[str, ...]:
        """Names of every node in viser's server-side scene, sorted."""
        return tuple(sorted(self.server.scene._handle_from_node_name))

    def stop(self) -> None:
        """Stop the server and wait until its port is closed (idempotent)."""
        if self._timer is not None and self._timer is not threading.current_thread():
            self._timer.cancel()
        with self._stopping:
            if not self._stopped.is_set():
                with contextlib.redirect_stdout(io.StringIO()):  # viser's "Server stopped"
                    self.server.stop()
                self._stopped.set()

    def stop_after(self, seconds: float) -> None:
        """Stop by itself after ``seconds``."""
        self._timer = threading.Timer(seconds, self.stop)
        self._timer.daemon = True
        self._timer.start()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the view stops (or ``timeout``); True when it has stopped."""
        return self._stopped.wait(timeout)

    @property
    def stopped(self) -> bool:
        return self._stopped.is_set()

    def __enter__(self) -> ArmView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _repr_html_(self) -> str:
        return (f'<iframe src="{self.url}" width="100%" height="520" '
                'style="border:none"></iframe>')


def view(robot: str | Path | Arm, *, lock_values: Mapping[str, float] | None = None,
         table: str | Path | LockTable | None = None, pose: Mapping[str, float] | None = None,
         port: int = 8080, samples: int = 6000, seed: int = 0,
         timeout: float | None = None, ee: str | None = None,
         xacro_args: Mapping[str, str] | None = None,
         package_dirs: Mapping[str, str | Path] | None = None) -> ArmView:
    """Serve a 3-D view of ``robot`` with ``lock_values`` on ``http://127.0.0.1:PORT/``.

    Args:
        robot: an :class:`~fta.robot.Arm`, a built-in name or a description file.
        lock_values: failed joints and their lock values (rad, or m).
        table: a lock-table folder (or :class:`~fta.tables.LockTable`): a slider over the first
            failed joint's lock value with the table's losses.
        pose: values of active joints (default 0, or mid-range where 0 is outside the limits).
        port: the port (0: a free one).
        samples, seed: configurations sampled for each workspace point cloud.
        timeout: stop by itself after this many seconds (default: run until :meth:`stop`).
        ee, xacro_args, package_dirs: as for :func:`fta.load`.

    Returns:
        The running :class:`ArmView` (``url``, ``stop()``, a context manager; shows itself in
        a notebook cell).

    Raises:
        OptionError: the port is in use or invalid. LockError, RobotError: as :func:`fta.lock`.
        TableMismatchError: the table was made for another arm.
    """
    _viser()
    _check_port(port)
    arm = robot if isinstance(robot, Arm) else load(robot, ee, xacro_args=xacro_args,
                                                    package_dirs=package_dirs)
    if table is not None and not isinstance(table, LockTable):
        table = LockTable.load(table)
    if table is not None and table.summary.get("urdf_sha256") != arm.urdf_sha256:
        raise TableMismatchError(
            f"'{table.folder}' is a table of '{table.summary.get('robot')}' (another URDF than "
            f"'{arm.name}')", path=str(table.folder), differences=["urdf_sha256"])
    if table is not None and not lock_values:  # the table's first joint at its best lock
        joint = table.joints[0]
        lock_values = {joint: float(table.best(joint, table.measures[0])["value"])}
    locked = lock(arm, lock_values) if lock_values else None
    theta = _rest_pose(arm)
    for name, value in (pose or {}).items():
        theta[arm.index(name)] = float(value)
    served = ArmView(arm, locked, table, theta, port, samples, seed, package_dirs)
    if timeout is not None:
        served.stop_after(timeout)
    return served
