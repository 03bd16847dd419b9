"""The one seam between sumo_pf and SUMO: libsumo (in-process), TraCI (socket) or sumo-gui.

This is the ONLY module of the package that imports ``libsumo`` / ``traci``.
Geometry conventions (front bumper, compass degrees) live in
:mod:`sumo_pf.sumo.conventions`; every fact quoted in :class:`SumoBackend` was
measured with ``tools/probe_sumo_conventions.py`` (SUMO 1.28.0, step 0.1 s).
"""

from __future__ import annotations

import contextlib
import io
import logging
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Callable, Literal, NamedTuple, Sequence

import numpy as np
import numpy.typing as npt
import traci
import traci.connection
from traci import constants as tc

from sumo_pf.sumo.errors import SumoPfError

__all__ = [
    "BackendKind",
    "StepListener",
    "SumoError",
    "SumoConnectionLost",
    "VehicleStates",
    "EgoLanes",
    "SumoBackend",
    "open_backend",
    "sumo_binary",
    "sumo_version",
    "sumo_option_names",
    "check_display",
    "EGO_VARIABLES",
    "KEEP_ROUTE",
    "MAY_LEAVE_NETWORK",
    "IGNORE_PERMISSIONS",
    "SPEED_MODE_ALL_CHECKS_OFF",
    "SPEED_MODE_DEFAULT",
    "LANE_CHANGE_MODE_OFF",
    "LANE_CHANGE_MODE_STRATEGIC",
    "LANE_CHANGE_MODE_DEFAULT",
    "NextLink",
    "LaneChangeBits",
    "LANE_CHANGE_BITS",
]

BackendKind = Literal["libsumo", "traci", "gui"]

#: Base class of TraCI step listeners (traci's; libsumo uses the same class).
StepListener = traci.StepListener

#: moveToXY keepRoute bits (SUMO 1.28 source/doc, behaviour measured, see SumoBackend):
KEEP_ROUTE = 1  #: bit 0: map onto the vehicle's route edges only (from the current route index on)
MAY_LEAVE_NETWORK = 2  #: bit 1: any edge, may even leave the road; keeps the exact x, y
IGNORE_PERMISSIONS = 4  #: bit 2: ignore lane permissions when mapping (NOT "keep lateral offset")

SPEED_MODE_DEFAULT = 31  #: SUMO's default speed mode (all safety checks on)
SPEED_MODE_ALL_CHECKS_OFF = 0  #: no safe-speed / accel / decel / right-of-way checks
LANE_CHANGE_MODE_OFF = 0  #: no autonomous lane changes at all
#: strategic changes only, unless in conflict with a TraCI request (bits 0-1 = 01): SUMO's
#: LC2013 then keeps a copy's strategic wish, adapts its speed for it and asks the target
#: lane's follower to cooperate (with mode 0 it cancels the wish first: ``cancelRequest``)
LANE_CHANGE_MODE_STRATEGIC = 1
LANE_CHANGE_MODE_DEFAULT = 1621  #: SUMO's default lane-change mode


@dataclass(frozen=True)
class LaneChangeBits:
    """The bits of SUMO's lane-change state (``traci.constants.LCA_*``): the direction
    wished, the reasons, and the blocked mask (any of them: the change cannot be made now)."""

    left: int = tc.LCA_LEFT
    right: int = tc.LCA_RIGHT
    strategic: int = tc.LCA_STRATEGIC
    cooperative: int = tc.LCA_COOPERATIVE
    speed_gain: int = tc.LCA_SPEEDGAIN
    keep_right: int = tc.LCA_KEEPRIGHT
    urgent: int = tc.LCA_URGENT
    blocked: int = tc.LCA_BLOCKED


#: SUMO's lane-change state bits (see :meth:`SumoBackend.lane_change_state`).
LANE_CHANGE_BITS = LaneChangeBits()


@dataclass(frozen=True)
class NextLink:
    """One upcoming link of a vehicle (``vehicle.getNextLinks``): the lane it leads to, whether
    it has priority, is open now for the vehicle, has foes; its state char (SUMO's
    ``linkState``: 'G' 'g' green/priority, 'y' yellow, 'r' red, 's' stop, 'w' allway, 'Z'
    zipper, 'M' 'm' major/minor unregulated, ...) and the length [m] of the link (its internal
    lane, 0 without). The first link is the one at the end of the vehicle's current lane."""

    lane_id: str
    has_priority: bool
    is_open: bool
    has_foe: bool
    via_lane_id: str
    state: str
    length: float

#: Variables subscribed per ego by :meth:`SumoBackend.subscribe_ego` (traci and libsumo share the values).
EGO_VARIABLES: tuple[int, ...] = (
    tc.VAR_POSITION,
    tc.VAR_ANGLE,
    tc.VAR_SPEED,
    tc.VAR_LANE_ID,
    tc.VAR_LANEPOSITION,
    tc.VAR_LANEPOSITION_LAT,
    tc.VAR_ROAD_ID,
    tc.VAR_ROUTE_INDEX,
)

#: Simulation variables subscribed once and delivered with every step.
_SIM_VARIABLES: tuple[int, ...] = (
    tc.VAR_TIME,
    tc.VAR_DEPARTED_VEHICLES_IDS,
    tc.VAR_ARRIVED_VEHICLES_IDS,
    tc.VAR_TELEPORT_STARTING_VEHICLES_IDS,
    tc.VAR_TELEPORT_ENDING_VEHICLES_IDS,
    tc.VAR_COLLIDING_VEHICLES_IDS,
)

_REMOVE_REASONS: dict[str, int] = {
    "arrived": tc.REMOVE_ARRIVED,
    "vaporized": tc.REMOVE_VAPORIZED,
    "teleport": tc.REMOVE_TELEPORT,
    "teleport_arrived": tc.REMOVE_TELEPORT_ARRIVED,
    "parking": tc.REMOVE_PARKING,
}


class SumoError(SumoPfError):
    """A SUMO call failed but the simulation is still usable; the message names the call and id."""


class SumoConnectionLost(SumoError):
    """SUMO died or the connection is closed; the simulation cannot be used any more."""


def _values(a: Any, n: int, kind: type) -> list[Any]:
    """``a`` (one value or one per vehicle) as a list of n Python values of ``kind``; a
    list of n such values (the loop's small-ego step) as it is."""
    if type(a) is list and len(a) == n:
        for v in a:
            if type(v) is not kind:
                break
        else:
            return a
    if type(a) is np.ndarray and a.shape == (n,):
        out: list[Any] = (a if a.dtype == kind else a.astype(kind)).tolist()
        return out
    out = np.broadcast_to(np.asarray(a, dtype=kind), (n,)).tolist()
    return out


@dataclass(frozen=True)
class VehicleStates:
    """Subscribed state of several vehicles at the current time, in SUMO's conventions.

    x, y: front-bumper centre [m]; angle_deg: compass [deg, 0 = north, clockwise];
    speed [m/s]; lane_pos: front bumper along the lane [m]; lateral_offset: from the
    lane centre, left positive [m]; route_index: index into the route (int64);
    lane_id / road_id: SUMO ids (internal junction lanes start with ':').
    """

    ids: tuple[str, ...]
    x: npt.NDArray[np.float64]
    y: npt.NDArray[np.float64]
    angle_deg: npt.NDArray[np.float64]
    speed: npt.NDArray[np.float64]
    lane_pos: npt.NDArray[np.float64]
    lateral_offset: npt.NDArray[np.float64]
    route_index: npt.NDArray[np.int64]
    lane_id: tuple[str, ...]
    road_id: tuple[str, ...]


class EgoLanes(NamedTuple):
    """The subscribed lanes of several vehicles (:meth:`SumoBackend.ego_lanes`): lane ids,
    front bumper along the lane [m], lateral offset from the lane centre [m], left positive."""

    lane_id: tuple[str, ...]
    lane_pos: list[float]
    lateral_offset: list[float]


def sumo_binary(gui: bool = False) -> str:
    """Absolute path of the real SUMO binary (``sumo`` or ``sumo-gui``) under ``sumo.SUMO_HOME/bin``.

    Not the ``sumo`` python wrapper script a venv puts on PATH.
    """
    try:
        import sumo  # the eclipse-sumo wheel
    except ImportError as e:  # pragma: no cover - depends on the install
        raise SumoError("package 'eclipse-sumo' is not installed: pip install eclipse-sumo==1.28.0") from e
    path = Path(sumo.SUMO_HOME) / "bin" / ("sumo-gui" if gui else "sumo")
    if not path.is_file():
        raise SumoError(f"SUMO binary not found at {path} (SUMO_HOME={sumo.SUMO_HOME})")
    return str(path)


def sumo_version(kind: BackendKind = "libsumo") -> str:
    """Version of the SUMO that ``kind`` runs (e.g. "1.28.0"): libsumo's own for
    'libsumo', the eclipse-sumo wheel's binaries for 'traci'/'gui'."""
    if kind == "libsumo":
        import libsumo

        return str(libsumo.getVersion()[1]).removeprefix("SUMO").strip()
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("eclipse-sumo")
    except PackageNotFoundError:  # pragma: no cover - depends on the install
        return str(traci.__version__)


def sumo_option_names() -> frozenset[str]:
    """SUMO's own command-line options (``--seed``, ``-e`` ...), as ``sumo --help`` lists them;
    empty when the binary cannot be run."""
    import re
    import subprocess

    try:
        text = subprocess.run([sumo_binary(), "--help"], capture_output=True, text=True, timeout=30).stdout
    except (SumoError, OSError, subprocess.SubprocessError):
        return frozenset()
    return frozenset(re.findall(r"(?<![\w-])(--?[A-Za-z][\w.-]*)", text))


def check_display() -> None:
    """sumo-gui needs a display; without one it would retry for a minute before failing."""
    import os

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise SumoError("sumo-gui needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set: "
                        "run on a desktop, set DISPLAY (e.g. DISPLAY=:0 or ssh -X), or use a virtual "
                        "display: xvfb-run -a sumo-pf run ... --gui")


def _libsumo_program() -> str:
    try:
        return sumo_binary()
    except SumoError:
        return "sumo"



def _ego_results(allres: dict[str, Any], vid: str) -> dict[int, Any]:
    """One ego's subscription results; SumoError naming it when there are none."""
    r = allres.get(vid)
    if not r or tc.VAR_POSITION not in r:
        raise SumoError(f"no subscription results for vehicle {vid!r} (unknown, not in the network any more, "
                        "or subscribe_ego() was not called)")
    return r  # type: ignore[no-any-return]

class SumoBackend:
    """A running SUMO simulation behind libsumo, socket TraCI or sumo-gui; use :func:`open_backend`.

    All methods take / return Python floats, ints, str or numpy arrays, and raise
    :class:`SumoError` (call failed, e.g. unknown id) or :class:`SumoConnectionLost`
    (SUMO died / closed) instead of backend-specific exceptions.  ``close()`` is
    idempotent; the context manager closes SUMO even when the body raises.

    SUMO conventions and pitfalls, measured by ``tools/probe_sumo_conventions.py``
    (SUMO 1.28.0, step 0.1 s, vType length 4.2 / maxSpeed 50 / decel 4.5 /
    emergencyDecel 9, lane speed limit 30 m/s):

    * Position = FRONT-bumper centre (inserted at lanePos 100 -> x = 100.000);
      angle = compass degrees (eastbound lane -> 90.00).  Convert with
      :mod:`sumo_pf.sumo.conventions`.
    * ``moveToXY`` takes effect at the NEXT ``simulationStep``: getPosition right
      after the call still returns the old pose (20.000), after one step exactly
      the target (22.000).  Without a new call the next step SUMO's own model
      drives again.  Subscription results likewise refer to the last step.
    * keepRoute bits: 1 = map onto the route (from the current route index on),
      2 = any edge / may leave the network, 4 = ignore lane permissions (it is NOT
      "keep lateral offset").  Without bit 2 and without the sublane model SUMO
      snaps the vehicle to the lane CENTRE: a target 0.60 m (0.30 m on a curve)
      off-centre came back with 0.600 m (0.300 m) error for keepRoute 0, 1, 4, 5;
      keepRoute 2, 3, 6 (bit 2 set) and any keepRoute with
      ``--lateral-resolution 0.4`` reproduced the target within 0.000 m with
      getLateralLanePosition = +0.600 / +0.300.  The angle is always taken as given.
    * Speed after moveToXY: SUMO reports distance/dt, BUT clamped and filtered
      by the speed mode unless you also call ``setSpeed``.  Profile 20 -> 5 -> 40 -> 70 m/s:
      default speed mode, no setSpeed: reported 19.10 when true 5 (decel limit),
      31.80 when true 40 or 70 (speed limit); speedMode 0 without setSpeed:
      5.00 ok, but still 31.80 for 40/70; default mode + setSpeed(v): garbage
      (19.55 / 15.76 / 18.10); speedMode 0 (or 32) + setSpeed(v) before moveToXY:
      exactly 20 / 5 / 40 / 70.  Followers use the reported speed (E3b: no
      collision, gap kept at >= 12.4 m behind an ego moved at 10 m/s).
    * Warnings (route AB -> curved BC -> junction -> CD, 15 m/s, 3 SUMO followers):
      keepRoute 1 without setSpeed -> 2x "performs emergency braking" on the curve,
      with or without laneChangeMode 0 / speedMode 0; speedMode 0 + laneChangeMode 0
      + setSpeed(v) -> 0 warnings (keepRoute 1, 2 with edge hint, 3 with or without hint).
      Driving on a lane with no link to the next route edge gives
      "performs emergency stop at the end of lane ... no connection to the next
      edge" (drive a lane that continues along the route).  A physically
      impossible command still warns legitimately: 20 -> 5 m/s in one 0.1 s step
      -> "emergency braking ... decel=150"; a jump > 1.1 x maxSpeed -> "moved by
      TraCI ... implied speed of 70.00 (exceeding maximum speed 50.00)".  No
      teleports were observed.
    * Route end: a vehicle driven by moveToXY never arrives by itself: pushed
      31 m past the end with keepRoute 1 it sits at lanePos = lane length
      (196.16), with keepRoute 3 it leaves the network (lanePos invalid) - in
      both cases it stays in the simulation.  Either ``remove(id, "arrived")``
      (REMOVE_ARRIVED: counted as arrival, written to tripinfo; SUMO lists it in
      getArrivedIDList immediately after the remove call, NOT after the next step -
      :meth:`arrived_ids` merges it into the next step's list), or stop calling
      moveToXY ~15 m before the end, ``set_speed(id, -1)`` + speed mode 31: it
      arrived 0.27 m before the end.
    * Looped routes (ring R0..R3 driven twice): keepRoute 1 (and 3) keep the route
      index monotone 0..7; keepRoute 0 and 2 (with or without edge hint) map onto
      the FIRST occurrence of the edge: index 0..3, 0..3 and the released vehicle
      drives a whole extra lap (arrived after 22.2 s instead of 1.7 s).
    * Cost per call (libsumo, in process, 3 runs) on this small net: moveToXY 1.5-3 us
      whatever the keepRoute (0/1/2) and hint (differences < 0.6 us, within noise); it
      grows with the lane shape points SUMO scans: on a 3-lane ring with 400 points per
      quarter and an 80-edge looped route keepRoute 3 costs ~3 ms (it scans the whole
      route), keepRoute 2 with hints ~230 us, ~155 us with matchThreshold 5 m
      (tools/writeback_study.py);
      moveTo(lane, pos) 0.35 us, setSpeed 0.26 us, getPosition 0.3-0.5 us,
      getSubscriptionResults (3 vars) 0.6-0.8 us; socket TraCI moveToXY ~27 us.
    * libsumo rejects numpy scalars: numpy.int64 lane index / numpy.float32 x ->
      TypeError; every argument is cast here.
    * libsumo pitfalls: a second ``libsumo.start`` silently replaces a running
      simulation (refused here).  Closing libsumo while a moveToXY is still
      pending (no step after it) poisons the NEXT libsumo simulation of the process:
      a vehicle with the same id is never inserted (getPosition = -1073741824), or the
      process crashes (libsumo's table of moved vehicles keeps the freed pointer);
      :meth:`close` therefore performs one step first when moves are pending
      (``Steering.detach(flush=True)`` likewise for a simulation the caller owns).
      Importing libsumo rebinds ``traci.exceptions.TraCIException`` to libsumo's
      class while ``traci.connection`` keeps raising the original: errors are
      caught by the classes traci.connection actually raises.

    Recommended write-back recipe per ego and step (see also :meth:`prepare_ego`):
    once ``set_speed_mode(id, 0)`` and ``set_lane_change_mode(id, 0)``; each step
    ``set_speed(id, v_true)`` then ``move_to_xy(id, edge, lane, x_b, y_b, angle,
    keep_route=1 | 2)`` (bit 0 keeps the route index monotone on loops, bit 1 keeps
    the exact lateral offset) - or ``keep_route=2`` with a 5 m threshold where that
    gives the same answer (see ``LoopOptions.write_back``); at the end of the route
    ``remove(id, "arrived")``.
    """

    def __init__(self, kind: BackendKind, sumo_args: Sequence[str], label: str = "sumo_pf") -> None:
        if kind not in ("libsumo", "traci", "gui"):
            raise SumoError(f"unknown backend kind {kind!r}: use 'libsumo', 'traci' or 'gui'")
        self.kind: BackendKind = kind
        self.label = str(label)
        self._closed = True
        self._lost = ""  # why SUMO was lost, once it was
        self._moves_pending = False
        self._removed_arrived: list[str] = []
        self._subscribed: set[str] = set()
        self._arrived: tuple[str, ...] = ()
        args = [str(a) for a in sumo_args]
        # libsumo runs SUMO in this process and only uses cmd[0] as a program name, so it
        # needs no eclipse-sumo wheel; TraCI and the GUI start the real binary.
        cmd = [_libsumo_program() if kind == "libsumo" else sumo_binary(gui=(kind == "gui"))] + args
        if kind == "libsumo":
            import libsumo

            self._errors: tuple[type[BaseException], ...] = (libsumo.TraCIException, libsumo.FatalTraCIError)
            self._fatal: tuple[type[BaseException], ...] = (libsumo.FatalTraCIError,)
            if libsumo.simulation.isLoaded():
                raise SumoError(
                    "a libsumo simulation is already running in this process; libsumo can run only one "
                    "(a second libsumo.start() would silently replace it): close the first one, or use "
                    "kind='traci' for parallel simulations"
                )
            try:
                libsumo.start(cmd)
            except self._errors as e:
                raise SumoConnectionLost(f"libsumo could not start SUMO with {cmd}: {e}") from e
            self._conn: Any = libsumo
            self._close_fn: Callable[[], None] = libsumo.close
        else:
            self._errors = (
                traci.connection.TraCIException,
                traci.connection.FatalTraCIError,
                OSError,
                EOFError,
            )
            self._fatal = (traci.connection.FatalTraCIError, OSError, EOFError)
            if kind == "gui":
                check_display()
                if "--start" not in args and "-S" not in args:
                    cmd.append("--start")
                if "--quit-on-end" not in args and "-Q" not in args:
                    cmd.append("--quit-on-end")
            try:
                # port=None: traci takes a free port (sumolib getFreeSocketPort) and retries on a clash;
                # doSwitch=False: never touch traci's hidden global connection.
                # traci prints " Retrying in 1 seconds" while SUMO loads: keep it off stdout
                # (it would land in the middle of a command's output), log it instead.
                chatter = io.StringIO()
                try:
                    with contextlib.redirect_stdout(chatter):
                        traci.start(cmd, label=self.label, doSwitch=False)
                finally:
                    for line in chatter.getvalue().splitlines():
                        if line.strip():
                            logging.getLogger(__name__).debug("traci: %s", line.strip())
                self._conn = traci.getConnection(self.label)
            except self._errors as e:
                raise SumoConnectionLost(f"could not start {cmd[0]} via TraCI (label {self.label!r}): {e}") from e
            self._close_fn = self._conn.close
        self.owns_simulation = True
        self._bind(subscribe=True)

    def _bind(self, subscribe: bool) -> None:
        self._closed = False
        self._stepped = False
        self._vehicle = self._conn.vehicle
        self._simulation = self._conn.simulation
        self._vtype = self._conn.vehicletype
        self._lane = self._conn.lane
        self._sim_state: dict[int, Any] = {}
        self._time: float | None = None  # the step's subscribed time [s] (None: asked by call)
        try:
            self._step_length = float(self._simulation.getDeltaT())
            # The per-step simulation facts come with the step's answer (one subscription)
            # instead of one call each: over TraCI every call is a socket round trip. Not
            # on an adopted connection: it would replace the user's own simulation subscription.
            if subscribe:
                self._simulation.subscribe(list(_SIM_VARIABLES))
        except self._errors as e:
            raise self._fail(e, "simulation.subscribe", None) from e
        self._sim_subscribed = subscribe

    @classmethod
    def adopt(cls, connection: Any, label: str | None = None) -> "SumoBackend":
        """A backend on a simulation the caller already runs: the ``traci`` module (its
        current connection), a ``traci.Connection`` (any label) or the ``libsumo`` module.

        It never starts, steps on its own, or closes that simulation (:meth:`close` only
        lets go of it); simulation facts are asked by call, not subscribed, so the caller's
        own simulation subscription stays as it is."""
        if isinstance(connection, SumoBackend):
            return connection
        self = cls.__new__(cls)
        self._lost = ""
        self._moves_pending = False
        self._removed_arrived = []
        self._subscribed = set()
        self._arrived = ()
        self.owns_simulation = False
        is_libsumo = getattr(connection, "isLibsumo", None)
        if getattr(connection, "__name__", "") == "libsumo" or (
                callable(is_libsumo) and is_libsumo() and not isinstance(connection, traci.connection.Connection)):
            self.kind = "libsumo"
            self.label = "libsumo" if label is None else str(label)
            self._errors = (connection.TraCIException, connection.FatalTraCIError)
            self._fatal = (connection.FatalTraCIError,)
            if not connection.simulation.isLoaded():
                raise SumoConnectionLost("libsumo has no simulation loaded: call libsumo.start([...]) first")
            self._conn = connection
        else:
            self.kind = "traci"
            self._errors = (traci.connection.TraCIException, traci.connection.FatalTraCIError, OSError, EOFError)
            self._fatal = (traci.connection.FatalTraCIError, OSError, EOFError)
            if isinstance(connection, traci.connection.Connection):
                conn = connection
            elif getattr(connection, "__name__", "") == "traci" and hasattr(connection, "getConnection"):
                try:
                    conn = traci.connection.check()  # the module's current connection
                except traci.connection.FatalTraCIError:
                    raise SumoConnectionLost("traci is not connected: call traci.start([...]) first") from None
            else:
                raise SumoError(f"cannot attach to {connection!r}: pass the traci module, a traci.Connection "
                                "(traci.getConnection(label)) or the libsumo module")
            self._conn = conn
            self.label = str(label if label is not None else getattr(conn, "_label", "traci"))
        self._close_fn = lambda: None
        self._bind(subscribe=False)
        return self

    # ----------------------------------------------------------------- lifecycle
    def __enter__(self) -> "SumoBackend":
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"t={self.time:g}s"
        return f"SumoBackend(kind={self.kind!r}, label={self.label!r}, {state})"

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran or SUMO was lost."""
        return self._closed

    @property
    def moves_pending(self) -> bool:
        """True while a moveToXY / moveTo sent since the last simulation step has not yet
        applied (it applies at the next step)."""
        return self._moves_pending

    def close(self) -> None:
        """End the simulation and SUMO; harmless when called twice or after SUMO died."""
        if self._closed:
            return
        self._closed = True
        if not self.owns_simulation:
            return  # an adopted simulation is the caller's to close
        if self.kind == "libsumo" and self._moves_pending:
            # Measured: closing with a pending moveToXY poisons the next libsumo simulation.
            try:
                self._simulation.step()
            except self._errors:
                pass
        try:
            self._close_fn()
        except self._errors:
            pass  # SUMO already gone: nothing left to close

    def _fail(self, e: BaseException, call: str, obj_id: str | None) -> SumoError:
        what = f"{call}({obj_id!r})" if obj_id is not None else call
        if isinstance(e, self._fatal):
            self.close()  # release the connection / traci label; errors of a dead SUMO are swallowed
            self._lost = f"SUMO connection lost during {what} [{self.kind}]: {e}"
            return SumoConnectionLost(self._lost)
        return SumoError(f"{what} failed [{self.kind}]: {e}")

    def _check_open(self, call: str) -> None:
        if self._closed:
            if self._lost:  # every later call names the cause, not just "closed"
                raise SumoConnectionLost(f"{call}: {self._lost}")
            raise SumoConnectionLost(f"{call}: the SUMO simulation ({self.kind}, {self.label!r}) is closed")

    # ---------------------------------------------------------------- simulation
    def step(self) -> None:
        """Advance one simulation step (moveToXY / setSpeed of this step take effect now)."""
        self._check_open("simulationStep")
        self._stepped = False
        try:
            self._simulation.step()  # step listeners (sumo_pf.attach) run inside this call
        except self._errors as e:
            raise self._fail(e, "simulationStep", None) from e
        if not self._stepped:
            self.after_step()

    def after_step(self) -> None:
        """Take in a simulation step made by anyone (this backend or the caller's own
        ``simulationStep``): the step's simulation facts and arrivals. Called once per step
        (by :meth:`step`, or by a step listener before it reads anything)."""
        if self._closed:
            self._check_open("simulation.getSubscriptionResults")
        try:
            state = self._sim_state = self._simulation.getSubscriptionResults() if self._sim_subscribed else {}
            arrived = self._sim_var(tc.VAR_ARRIVED_VEHICLES_IDS, "getArrivedIDList")
        except self._errors as e:
            raise self._fail(e, "simulation.getSubscriptionResults", None) from e
        t = state.get(tc.VAR_TIME)
        self._time = None if t is None else float(t)
        self._stepped = True
        self._moves_pending = False
        if self._removed_arrived:
            self._arrived = tuple(self._removed_arrived) + tuple(arrived)
            self._removed_arrived = []
        else:
            self._arrived = tuple(arrived)

    def add_step_listener(self, listener: Any) -> int:
        """Register a ``traci.StepListener``: its ``step(t)`` runs after every simulation
        step of this connection, whoever calls it (traci and libsumo alike)."""
        self._check_open("addStepListener")
        lid = self._conn.addStepListener(listener)
        if lid is None:
            raise SumoError(f"{self.kind} refused the step listener {listener!r} (not a traci.StepListener)")
        return int(lid)

    def remove_step_listener(self, listener_id: int) -> None:
        """Unregister a step listener (also after SUMO closed: libsumo keeps its listeners
        for the next simulation of the process)."""
        try:
            self._conn.removeStepListener(int(listener_id))
        except Exception:
            pass

    def get_option(self, name: str) -> str:
        """The value of a SUMO option of the running simulation (e.g. 'net-file', absolute path)."""
        return str(self._sim_get_arg("getOption", str(name)))

    def _sim_get_arg(self, name: str, *args: Any) -> Any:
        self._check_open(f"simulation.{name}")
        try:
            return getattr(self._simulation, name)(*args)
        except self._errors as e:
            raise self._fail(e, f"simulation.{name}", None) from e

    def _sim_get(self, name: str) -> Any:
        self._check_open(f"simulation.{name}")
        try:
            return getattr(self._simulation, name)()
        except self._errors as e:
            raise self._fail(e, f"simulation.{name}", None) from e

    def _sim_var(self, var: int, name: str) -> Any:
        """A subscribed simulation variable of the last step (before the first step: asked)."""
        if self._closed:
            self._check_open(f"simulation.{name}")
        hit = self._sim_state.get(var)
        return self._sim_get(name) if hit is None else hit

    @property
    def time(self) -> float:
        """Current simulation time [s] (the last step's subscribed value, else asked)."""
        t = self._time
        return float(self._sim_var(tc.VAR_TIME, "getTime")) if t is None or self._closed else t

    @property
    def step_length(self) -> float:
        """Simulation step length dt [s]."""
        return self._step_length

    def min_expected_number(self) -> int:
        """Vehicles running or still to be inserted; 0 = the scenario is over."""
        return int(self._sim_get("getMinExpectedNumber"))

    def departed_ids(self) -> list[str]:
        """Vehicles inserted in the last step."""
        return list(self._sim_var(tc.VAR_DEPARTED_VEHICLES_IDS, "getDepartedIDList"))

    def arrived_ids(self) -> list[str]:
        """Vehicles that arrived in the last step, including those removed with reason 'arrived' before it."""
        self._check_open("simulation.getArrivedIDList")
        return list(self._arrived)

    def starting_teleport_ids(self) -> list[str]:
        """Vehicles that started a teleport in the last step."""
        return list(self._sim_var(tc.VAR_TELEPORT_STARTING_VEHICLES_IDS, "getStartingTeleportIDList"))

    def ending_teleport_ids(self) -> list[str]:
        """Vehicles that ended a teleport in the last step."""
        return list(self._sim_var(tc.VAR_TELEPORT_ENDING_VEHICLES_IDS, "getEndingTeleportIDList"))

    def colliding_ids(self) -> list[str]:
        """Vehicles involved in a collision in the last step."""
        return list(self._sim_var(tc.VAR_COLLIDING_VEHICLES_IDS, "getCollidingVehiclesIDList"))

    def vehicle_ids(self) -> list[str]:
        """Vehicles currently in the network."""
        self._check_open("vehicle.getIDList")
        try:
            return list(self._vehicle.getIDList())
        except self._errors as e:
            raise self._fail(e, "vehicle.getIDList", None) from e

    # -------------------------------------------------------------- subscriptions
    def _veh(self, call: str, veh_id: str, *args: Any) -> Any:
        """Call vehicle.<call>(veh_id, *args) with error translation."""
        if self._closed:
            self._check_open(f"vehicle.{call}")
        try:
            return getattr(self._vehicle, call)(veh_id, *args)
        except self._errors as e:
            raise self._fail(e, f"vehicle.{call}", veh_id) from e

    def subscribe(self, veh_id: str, var_ids: Sequence[int]) -> None:
        """Subscribe vehicle variables (traci/libsumo constants) for every following step."""
        self._veh("subscribe", str(veh_id), [int(v) for v in var_ids])
        self._subscribed.add(str(veh_id))

    def unsubscribe(self, veh_id: str) -> None:
        """End the variable subscription of a vehicle (no-op when it has none)."""
        if str(veh_id) in self._subscribed:
            self._subscribed.discard(str(veh_id))
            self._veh("unsubscribe", str(veh_id))

    def subscribe_ego(self, veh_id: str) -> None:
        """Subscribe :data:`EGO_VARIABLES` for an ego (results are available immediately)."""
        self.subscribe(veh_id, EGO_VARIABLES)

    def _all_subscription_results(self) -> dict[str, Any]:
        if self._closed:
            self._check_open("vehicle.getAllSubscriptionResults")
        try:
            return self._vehicle.getAllSubscriptionResults()  # type: ignore[no-any-return]
        except self._errors as e:
            raise self._fail(e, "vehicle.getAllSubscriptionResults", None) from e

    def ego_states(self, veh_ids: Sequence[str]) -> VehicleStates:
        """Subscribed state of ``veh_ids`` (subscribed with :meth:`subscribe_ego`), as arrays.

        Raises SumoError naming the first id without subscription results (unknown,
        left the network, or not subscribed).
        """
        allres = self._all_subscription_results()
        n = len(veh_ids)
        x = np.empty(n)
        y = np.empty(n)
        ang = np.empty(n)
        v = np.empty(n)
        lpos = np.empty(n)
        lat = np.empty(n)
        ridx = np.empty(n, dtype=np.int64)
        lanes: list[str] = []
        roads: list[str] = []
        for i, vid in enumerate(veh_ids):
            r = _ego_results(allres, vid)
            x[i], y[i] = r[tc.VAR_POSITION]
            ang[i] = r[tc.VAR_ANGLE]
            v[i] = r[tc.VAR_SPEED]
            lpos[i] = r[tc.VAR_LANEPOSITION]
            lat[i] = r[tc.VAR_LANEPOSITION_LAT]
            ridx[i] = r[tc.VAR_ROUTE_INDEX]
            lanes.append(r[tc.VAR_LANE_ID])
            roads.append(r[tc.VAR_ROAD_ID])
        return VehicleStates(tuple(veh_ids), x, y, ang, v, lpos, lat, ridx, tuple(lanes), tuple(roads))

    def ego_lanes(self, veh_ids: Sequence[str]) -> EgoLanes:
        """The lanes of :meth:`ego_states` alone (lane id, position [m], lateral offset [m], as
        Python values): what the loop's few-ego step reads of the subscription each step."""
        allres = self._all_subscription_results()
        lanes, pos, lat = [], [], []
        for vid in veh_ids:
            r = _ego_results(allres, vid)
            lanes.append(r[tc.VAR_LANE_ID])
            pos.append(float(r[tc.VAR_LANEPOSITION]))
            lat.append(float(r[tc.VAR_LANEPOSITION_LAT]))
        return EgoLanes(tuple(lanes), pos, lat)

    def subscription_results(self, veh_id: str) -> dict[int, Any]:
        """Raw subscription results {variable id: value} of one vehicle for the last step."""
        r = self._veh("getSubscriptionResults", str(veh_id))
        if not r:
            raise SumoError(f"no subscription results for vehicle {veh_id!r}")
        return dict(r)

    # ------------------------------------------------------------------- writing
    def move_to_xy(
        self,
        veh_id: str,
        edge_id: str,
        lane_index: int,
        x: float,
        y: float,
        angle_deg: float,
        keep_route: int = KEEP_ROUTE | MAY_LEAVE_NETWORK,
        match_threshold: float = 100.0,
    ) -> None:
        """Place the FRONT bumper at (x, y) [m] with compass angle [deg]; effective after the next step.

        edge_id / lane_index: placement hints ('' / -1 = none); keep_route: bitset
        (1 route, 2 any edge + exact x/y, 4 ignore permissions); match_threshold [m].
        """
        if self._closed:
            self._check_open("vehicle.moveToXY")
        try:
            self._vehicle.moveToXY(
                str(veh_id), str(edge_id), int(lane_index), float(x), float(y), float(angle_deg),
                int(keep_route), float(match_threshold),
            )
        except self._errors as e:
            raise self._fail(e, "vehicle.moveToXY", veh_id) from e
        self._moves_pending = True

    def set_speed_move_xy(
        self,
        veh_ids: Sequence[str],
        speeds: npt.ArrayLike,
        edge_ids: Sequence[str],
        lane_indices: Sequence[int],
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        angle_deg: npt.ArrayLike,
        keep_route: npt.ArrayLike = KEEP_ROUTE | MAY_LEAVE_NETWORK,
        match_threshold: npt.ArrayLike = 100.0,
        previous: bool = False,
    ) -> None:
        """Batched write-back: ``set_speed(id, v)`` then ``move_to_xy(...)`` for every vehicle,
        in one loop (same calls, same order as one by one; arguments cast once).
        keep_route / match_threshold [m]: one value for all, or one per vehicle.
        previous: ``setPreviousSpeed`` instead of ``setSpeed`` (the speed SUMO and the
        followers see for this step, without capping SUMO's own driver: see
        :mod:`sumo_pf.sumo.driver`)."""
        if self._closed:
            self._check_open("vehicle.moveToXY")
        set_speed = self._vehicle.setPreviousSpeed if previous else self._vehicle.setSpeed
        move = self._vehicle.moveToXY
        n = len(veh_ids)
        kr, mt = _values(keep_route, n, int), _values(match_threshold, n, float)
        vid = None
        try:
            for vid, v, e, ln, xx, yy, a, k, m in zip(veh_ids, _values(speeds, n, float), edge_ids, lane_indices,
                                                       _values(x, n, float), _values(y, n, float),
                                                       _values(angle_deg, n, float), kr, mt):
                set_speed(vid, v)
                move(vid, e, ln, xx, yy, a, k, m)
        except self._errors as exc:
            raise self._fail(exc, "vehicle.setSpeed/moveToXY", vid) from exc
        except TypeError as exc:  # a non-str id / non-int lane slipped through
            raise SumoError(f"set_speed_move_xy({vid!r}): bad argument type: {exc}") from exc
        if len(veh_ids):
            self._moves_pending = True

    def move_to(self, veh_id: str, lane_id: str, pos: float) -> None:
        """Place the front bumper at ``pos`` [m] along lane ``lane_id`` (lane centre)."""
        self._veh("moveTo", str(veh_id), str(lane_id), float(pos))
        self._moves_pending = True

    def set_speed(self, veh_id: str, speed: float) -> None:
        """Fix the speed [m/s] SUMO uses and reports; -1 gives control back to SUMO."""
        self._veh("setSpeed", str(veh_id), float(speed))

    def set_previous_speed(self, veh_id: str, speed: float) -> None:
        """Set the speed [m/s] SUMO takes as the vehicle's current one (followers see it, the
        driver model starts from it) without commanding a speed (no TraCI speed cap)."""
        self._veh("setPreviousSpeed", str(veh_id), float(speed))

    def set_speed_mode(self, veh_id: str, mode: int) -> None:
        """Speed-mode bitset (31 SUMO default, 0 all checks off)."""
        self._veh("setSpeedMode", str(veh_id), int(mode))

    def get_speed_mode(self, veh_id: str) -> int:
        """Speed-mode bitset of the vehicle."""
        return int(self._veh("getSpeedMode", str(veh_id)))

    def get_lane_change_mode(self, veh_id: str) -> int:
        """Lane-change-mode bitset of the vehicle."""
        return int(self._veh("getLaneChangeMode", str(veh_id)))

    def set_lane_change_mode(self, veh_id: str, mode: int) -> None:
        """Lane-change-mode bitset (0 = SUMO never changes lanes by itself)."""
        self._veh("setLaneChangeMode", str(veh_id), int(mode))

    def lane_change_state(self, veh_id: str, direction: int) -> int:
        """What SUMO's lane-change model (the vehicle's vType: LC2013's lcStrategic,
        lcSpeedGain, lcCooperative, lcKeepRight ...) wants for a change to ``direction``
        (+1 left, -1 right), before TraCI's lane-change mode filters it
        (``vehicle.getLaneChangeState(...)[0]``): a bitset of :data:`LANE_CHANGE_BITS`.
        Holds for egos placed with moveToXY under lane-change mode 0 or
        :data:`LANE_CHANGE_MODE_STRATEGIC` (the state's first value is before that filter)."""
        return int(self._veh("getLaneChangeState", str(veh_id), int(direction))[0])

    def prepare_ego(self, veh_id: str, speed_mode: int = SPEED_MODE_ALL_CHECKS_OFF) -> None:
        """Hand an ego to an external controller: speed mode (0: all checks off; 31 when SUMO's
        driver keeps choosing the speed), lane-change mode 0, subscribe its state."""
        self.set_speed_mode(veh_id, speed_mode)
        self.set_lane_change_mode(veh_id, LANE_CHANGE_MODE_OFF)
        self.subscribe_ego(veh_id)

    def release_ego(self, veh_id: str, speed_mode: int = SPEED_MODE_DEFAULT, lane_change_mode: int = 1621) -> None:
        """Hand an ego back to SUMO: its speed mode and lane-change mode (the ones it had),
        ``setSpeed(-1)`` (SUMO's own speed), and no more state subscription. A moveToXY
        already sent still applies at the next step; after it SUMO drives."""
        self.set_speed(veh_id, -1.0)
        self.set_speed_mode(veh_id, speed_mode)
        self.set_lane_change_mode(veh_id, lane_change_mode)
        if str(veh_id) in self._subscribed:
            self._veh("unsubscribe", str(veh_id))
            self._subscribed.discard(str(veh_id))

    # -------------------------------------------------------- drawn objects (GUI)
    def _shape_call(self, domain: str, call: str, obj_id: str, *args: Any) -> Any:
        self._check_open(f"{domain}.{call}")
        try:
            return getattr(getattr(self._conn, domain), call)(obj_id, *args)
        except self._errors as e:
            raise self._fail(e, f"{domain}.{call}", obj_id) from e

    def add_polygon(self, polygon_id: str, shape: npt.ArrayLike, color: tuple[int, int, int, int],
                    layer: int = 50, line_width: float = 0.3) -> None:
        """An unfilled polygon (a polyline) through ``shape`` (n, 2) [m]; drawn by sumo-gui."""
        pts = [(float(x), float(y)) for x, y in np.asarray(shape, dtype=float).reshape(-1, 2)]
        self._shape_call("polygon", "add", str(polygon_id), pts, tuple(int(c) for c in color), False,
                         "sumo_pf", int(layer), float(line_width))

    def remove_polygon(self, polygon_id: str) -> None:
        self._shape_call("polygon", "remove", str(polygon_id))

    def polygon_ids(self) -> list[str]:
        self._check_open("polygon.getIDList")
        return list(self._conn.polygon.getIDList())

    def polygon_shape(self, polygon_id: str) -> npt.NDArray[np.float64]:
        return np.asarray(self._shape_call("polygon", "getShape", str(polygon_id)), dtype=float).reshape(-1, 2)

    def add_poi(self, poi_id: str, x: float, y: float, color: tuple[int, int, int, int], layer: int = 60,
                size: float = 1.0) -> None:
        """A point of interest at (x, y) [m] (a dot of ``size`` [m] in sumo-gui)."""
        self._shape_call("poi", "add", str(poi_id), float(x), float(y), tuple(int(c) for c in color), "sumo_pf",
                         int(layer), "", float(size), float(size))

    def set_poi_positions(self, poi_ids: Sequence[str], x: npt.ArrayLike, y: npt.ArrayLike) -> None:
        """Move POIs to (x, y) [m] (one call each)."""
        for pid, xx, yy in zip(poi_ids, np.asarray(x, dtype=float).tolist(), np.asarray(y, dtype=float).tolist()):
            self._shape_call("poi", "setPosition", str(pid), xx, yy)

    def poi_position(self, poi_id: str) -> tuple[float, float]:
        px, py = self._shape_call("poi", "getPosition", str(poi_id))
        return float(px), float(py)

    def poi_ids(self) -> list[str]:
        self._check_open("poi.getIDList")
        return list(self._conn.poi.getIDList())

    def remove_poi(self, poi_id: str) -> None:
        self._shape_call("poi", "remove", str(poi_id))

    def set_route(self, veh_id: str, edge_ids: Sequence[str]) -> None:
        """Replace the route; the first edge must be the current one."""
        self._veh("setRoute", str(veh_id), [str(e) for e in edge_ids])

    def remove(self, veh_id: str, reason: str = "arrived") -> None:
        """Remove a vehicle now; reason 'arrived' counts as a normal arrival (tripinfo, arrived_ids)."""
        try:
            code = _REMOVE_REASONS[reason]
        except KeyError:
            raise SumoError(f"unknown remove reason {reason!r}: use one of {sorted(_REMOVE_REASONS)}") from None
        # Measured (SUMO 1.28, libsumo): removing a vehicle that still has a variable
        # subscription makes the NEXT simulationStep fail with "Vehicle is not known";
        # unsubscribing first avoids it.
        if str(veh_id) in self._subscribed:
            self._veh("unsubscribe", str(veh_id))
            self._subscribed.discard(str(veh_id))
        self._veh("remove", str(veh_id), code)
        if code == tc.REMOVE_ARRIVED:
            self._removed_arrived.append(str(veh_id))

    # ------------------------------------------------------------------- reading
    def get_route(self, veh_id: str) -> list[str]:
        """Edge ids of the vehicle's route."""
        return list(self._veh("getRoute", str(veh_id)))

    def get_leader(self, veh_id: str, dist: float) -> tuple[str, float] | None:
        """(leader id, gap [m] from our front bumper + minGap to its back) within dist, or None."""
        r = self._veh("getLeader", str(veh_id), float(dist))
        if not r or not r[0]:
            return None
        return str(r[0]), float(r[1])

    def get_follow_speed(self, veh_id: str, speed: float, gap: float, leader_speed: float,
                         leader_max_decel: float, leader_id: str = "") -> float:
        """SUMO's car-following safe speed [m/s] behind a leader (the vType's own model)."""
        return float(self._veh("getFollowSpeed", str(veh_id), float(speed), float(gap),
                               float(leader_speed), float(leader_max_decel), str(leader_id)))

    def get_stop_speed(self, veh_id: str, speed: float, gap: float) -> float:
        """SUMO's car-following speed [m/s] to stop within ``gap`` [m] (red lights)."""
        return float(self._veh("getStopSpeed", str(veh_id), float(speed), float(gap)))

    def get_next_tls(self, veh_id: str, first: bool = False) -> list[tuple[str, int, float, str]]:
        """Upcoming traffic lights: (tls id, link index, distance [m], state char); ``first``:
        the nearest alone (a list of at most one)."""
        got = self._veh("getNextTLS", str(veh_id))
        return [(str(a), int(b), float(c), str(d)) for a, b, c, d in (got[:1] if first else got)]

    def get_speed_without_traci(self, veh_id: str) -> float:
        """The speed [m/s] SUMO's own driver model chose in the last step (``getSpeedWithoutTraCI``);
        capped by a ``setSpeed`` command, not by ``moveToXY``/``setPreviousSpeed``."""
        return float(self._veh("getSpeedWithoutTraCI", str(veh_id)))

    def get_next_links(self, veh_id: str) -> list[NextLink]:
        """Upcoming links along the vehicle's best lanes (``vehicle.getNextLinks``)."""
        out = []
        for r in self._veh("getNextLinks", str(veh_id)):
            out.append(NextLink(str(r[0]), bool(r[1]), bool(r[2]), bool(r[3]), str(r[4]), str(r[5]), float(r[7])))
        return out

    def is_stopped(self, veh_id: str) -> bool:
        """True while the vehicle is at a planned stop (``getStopState`` bit 0)."""
        return bool(int(self._veh("getStopState", str(veh_id))) & 1)

    def get_waiting_time(self, veh_id: str) -> float:
        """Time [s] the vehicle has been standing (speed < 0.1 m/s) since it last moved."""
        return float(self._veh("getWaitingTime", str(veh_id)))

    def get_emergency_decel(self, veh_id: str) -> float:
        """Emergency (maximum physical) deceleration [m/s^2] of the vehicle."""
        return float(self._veh("getEmergencyDecel", str(veh_id)))

    def get_allowed_speed(self, veh_id: str) -> float:
        """Lane speed limit times the vehicle's speed factor [m/s]."""
        return float(self._veh("getAllowedSpeed", str(veh_id)))

    def get_max_speed(self, veh_id: str) -> float:
        return float(self._veh("getMaxSpeed", str(veh_id)))

    def get_accel(self, veh_id: str) -> float:
        """Comfortable acceleration [m/s^2] of the vehicle's type."""
        return float(self._veh("getAccel", str(veh_id)))

    def get_decel(self, veh_id: str) -> float:
        """Comfortable deceleration [m/s^2] of the vehicle's type."""
        return float(self._veh("getDecel", str(veh_id)))

    def get_speed_factor(self, veh_id: str) -> float:
        """The vehicle's speed factor (multiplies lane speed limits)."""
        return float(self._veh("getSpeedFactor", str(veh_id)))

    def get_lane_position(self, veh_id: str) -> float:
        """Front bumper's distance along its lane [m]."""
        return float(self._veh("getLanePosition", str(veh_id)))

    def get_lane_index(self, veh_id: str) -> int:
        return int(self._veh("getLaneIndex", str(veh_id)))

    def get_length(self, veh_id: str) -> float:
        """Vehicle length [m] (front bumper to back)."""
        return float(self._veh("getLength", str(veh_id)))

    def get_route_index(self, veh_id: str) -> int:
        """Index of the current edge in the route (-1 before insertion)."""
        return int(self._veh("getRouteIndex", str(veh_id)))

    def get_position(self, veh_id: str) -> tuple[float, float]:
        """Front-bumper centre (x, y) [m] at the last step (unsubscribed getter)."""
        px, py = self._veh("getPosition", str(veh_id))
        return float(px), float(py)

    def get_angle(self, veh_id: str) -> float:
        """Compass angle [deg] at the last step."""
        return float(self._veh("getAngle", str(veh_id)))

    def get_speed(self, veh_id: str) -> float:
        """Speed [m/s] SUMO reports (and followers see) at the last step."""
        return float(self._veh("getSpeed", str(veh_id)))

    def get_lane_id(self, veh_id: str) -> str:
        """Current lane id ('' when off the network)."""
        return str(self._veh("getLaneID", str(veh_id)))

    def get_type(self, veh_id: str) -> str:
        """Vehicle type id."""
        return str(self._veh("getTypeID", str(veh_id)))

    def get_param(self, veh_id: str, key: str) -> str:
        """Generic vehicle parameter ``key`` ('' if unset; vType params are NOT inherited here)."""
        return str(self._veh("getParameter", str(veh_id), str(key)))

    def _vt(self, call: str, type_id: str, *args: Any) -> Any:
        self._check_open(f"vehicletype.{call}")
        try:
            return getattr(self._vtype, call)(type_id, *args)
        except self._errors as e:
            raise self._fail(e, f"vehicletype.{call}", type_id) from e

    def get_type_param(self, type_id: str, key: str) -> str:
        """Generic vType parameter ``key`` ('' if unset)."""
        return str(self._vt("getParameter", str(type_id), str(key)))

    def end_time(self) -> float | None:
        """The end time SUMO was started with (``--end`` or the config's ``<time><end>``) [s];
        None when there is none (SUMO then runs until no vehicle is left)."""
        end = float(self._sim_get("getEndTime"))
        return end if end >= 0 else None

    def vtype_ids(self) -> list[str]:
        """Every vType SUMO knows (loaded so far), SUMO's defaults included."""
        self._check_open("vehicletype.getIDList")
        try:
            return [str(t) for t in self._vtype.getIDList()]
        except self._errors as e:
            raise self._fail(e, "vehicletype.getIDList", None) from e

    def vtype_length(self, type_id: str) -> float:
        """vType length, bumper to bumper [m]."""
        return float(self._vt("getLength", str(type_id)))

    def vtype_min_gap(self, type_id: str) -> float:
        """vType minGap [m]."""
        return float(self._vt("getMinGap", str(type_id)))

    def vtype_width(self, type_id: str) -> float:
        """vType width [m]."""
        return float(self._vt("getWidth", str(type_id)))

    def _ln(self, call: str, lane_id: str) -> Any:
        self._check_open(f"lane.{call}")
        try:
            return getattr(self._lane, call)(lane_id)
        except self._errors as e:
            raise self._fail(e, f"lane.{call}", lane_id) from e

    def lane_shape(self, lane_id: str) -> npt.NDArray[np.float64]:
        """Lane centre line as an (n, 2) array [m]."""
        return np.asarray(self._ln("getShape", str(lane_id)), dtype=np.float64).reshape(-1, 2)

    def lane_length(self, lane_id: str) -> float:
        """Lane length [m]."""
        return float(self._ln("getLength", str(lane_id)))

    def lane_max_speed(self, lane_id: str) -> float:
        """Lane speed limit [m/s]."""
        return float(self._ln("getMaxSpeed", str(lane_id)))

    def lane_successors(self, lane_id: str) -> list[str]:
        """The lanes a vehicle enters at the end of ``lane_id``: each link's internal (via)
        lane, or its target lane when it has none."""
        return [str(lk[4]) if len(lk) > 4 and lk[4] else str(lk[0]) for lk in self._ln("getLinks", str(lane_id))]

    def lane_link_states(self, lane_id: str) -> list[tuple[str, str]]:
        """Each link at the end of ``lane_id``: (the lane it leads to, its state now: SUMO's
        link state character, e.g. 'G', 'y', 'r' at a traffic light, 'M' / 'm' at a
        priority junction)."""
        return [(str(lk[0]), str(lk[5])) for lk in self._ln("getLinks", str(lane_id))]

    def lane_width(self, lane_id: str) -> float:
        """Lane width [m]."""
        return float(self._ln("getWidth", str(lane_id)))


def open_backend(kind: BackendKind, sumo_args: Sequence[str], label: str = "sumo_pf") -> SumoBackend:
    """Start SUMO and return the backend; use as ``with open_backend("libsumo", [...]) as sim:``.

    kind: 'libsumo' (in process, fastest, one per process), 'traci' (socket,
    several in parallel with distinct labels) or 'gui' (sumo-gui over TraCI);
    sumo_args: SUMO command-line options without the binary (e.g. ['-c', 'x.sumocfg']);
    label: TraCI connection label (must be unique among open traci backends).
    """
    if isinstance(sumo_args, (str, bytes)):
        raise SumoError("sumo_args must be a list of options, e.g. ['-c', 'run.sumocfg'], not a string")
    return SumoBackend(kind, sumo_args, label=label)

