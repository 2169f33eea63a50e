"""The Unitree Go2 base: odometry in, discrete actions out, always ending in a stop.

Two layers, as lerobot splits a robot from its bus: :class:`Go2Robot` is the safety and
control loop (connect/disconnect as a context manager, closed-loop actions through
:class:`~effinav.robots.go2_control.ActionController`, a stop on every way out), and a
:class:`Go2Transport` moves bytes. :class:`DdsTransport` speaks the Go2's own DDS API through
unitree_sdk2py (the ``go2`` extra, imported lazily): odometry from ``rt/sportmodestate``
(position + IMU yaw), commands as SportClient ``Move(vx, vy, vyaw)`` / ``StopMove`` requests
on ``rt/api/sport/request``. Tests swap in a fake robot on the loopback DDS domain.
"""

from __future__ import annotations

import abc
import logging
import threading
import time
from collections.abc import Callable

from effinav.optional import DeviceUnavailableError, MissingExtraError
from effinav.robots.go2_control import (
    ActionController,
    Go2ControlConfig,
    Odometry,
    Velocity,
    map_pose,
)
from effinav.types import Action, Pose

log = logging.getLogger(__name__)

SPORT_STATE_TOPIC = "rt/sportmodestate"
MISSING_EXTRA = "the Go2 needs unitree_sdk2py: pip install -e '.[go2]'"


class Go2Transport(abc.ABC):
    """How odometry arrives and velocity commands leave; no control logic here."""

    @abc.abstractmethod
    def connect(self) -> None: ...

    @abc.abstractmethod
    def odometry(self) -> Odometry | None:
        """The latest sample (stamped on arrival), or None before the first."""

    @abc.abstractmethod
    def move(self, velocity: Velocity) -> None: ...

    @abc.abstractmethod
    def stop(self) -> None:
        """Stop walking now (the robot keeps standing)."""

    @abc.abstractmethod
    def disconnect(self) -> None: ...


class DdsTransport(Go2Transport):
    """unitree_sdk2py over CycloneDDS on ``network_interface`` (the Ethernet port wired to
    the Go2, 192.168.123.x) and DDS ``domain_id`` (0 on the robot). unitree_sdk2py keeps one
    DDS participant per process, so one process talks to one domain."""

    def __init__(self, network_interface: str | None = "eth0", domain_id: int = 0,
                 rpc_timeout_s: float = 0.5, clock: Callable[[], float] = time.monotonic):
        self.network_interface = network_interface
        self.domain_id = domain_id
        self.rpc_timeout_s = rpc_timeout_s
        self._clock = clock
        self._latest: Odometry | None = None
        self._lock = threading.Lock()
        self._client = None
        self._subscriber = None

    def connect(self) -> None:
        try:
            from unitree_sdk2py.core.channel import ChannelFactoryInitialize, ChannelSubscriber
            from unitree_sdk2py.go2.sport.sport_client import SportClient
            from unitree_sdk2py.idl.unitree_go.msg.dds_ import SportModeState_
        except ImportError as exc:
            raise MissingExtraError(f"{MISSING_EXTRA} ({exc})") from exc
        ChannelFactoryInitialize(self.domain_id, self.network_interface)
        subscriber = ChannelSubscriber(SPORT_STATE_TOPIC, SportModeState_)
        subscriber.Init(self._on_state, 10)
        self._subscriber = subscriber
        client = SportClient()
        client.SetTimeout(self.rpc_timeout_s)
        client.Init()
        self._client = client

    def _on_state(self, state) -> None:
        sample = Odometry(float(state.position[0]), float(state.position[1]),
                          float(state.imu_state.rpy[2]), self._clock())
        with self._lock:
            self._latest = sample

    def odometry(self) -> Odometry | None:
        with self._lock:
            return self._latest

    def move(self, velocity: Velocity) -> None:
        if self._client is None:
            raise RuntimeError("the Go2 transport is not connected")
        self._client.Move(velocity.vx, velocity.vy, velocity.vyaw)

    def stop(self) -> None:
        if self._client is None:
            return
        # Move(0, 0, 0) needs no reply, so it lands even while StopMove waits for its own.
        self._client.Move(0.0, 0.0, 0.0)
        code = self._client.StopMove()
        if code != 0:
            log.warning("Go2 StopMove returned %s (3104 = no reply in time; the zero Move "
                        "was sent first)", code)

    def disconnect(self) -> None:
        subscriber, self._subscriber = self._subscriber, None
        if subscriber is not None:
            subscriber.Close()
        self._client = None


class Go2Robot:
    """A connected Go2: map-frame odometry and closed-loop discrete actions.

    Every exit stops the robot: the end of each action, any exception inside one (Ctrl-C
    included, which is re-raised after the stop), a stale-odometry watchdog, and
    ``disconnect`` (so a ``with Go2Robot(...)`` block ends standing still)."""

    def __init__(self, transport: Go2Transport, config: Go2ControlConfig | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        self.transport = transport
        self.config = config or Go2ControlConfig()
        self.controller = ActionController(self.config)
        self._clock, self._sleep = clock, sleep
        self.origin: Odometry | None = None
        """The odometry sample at connect: the map frame's origin."""
        self.connected = False

    def connect(self, timeout_s: float = 5.0) -> None:
        """Open the transport and wait for odometry; the first sample becomes the origin."""
        self.transport.connect()
        self.connected = True
        deadline = self._clock() + timeout_s
        while (sample := self.transport.odometry()) is None:
            if self._clock() > deadline:
                self.disconnect()
                raise DeviceUnavailableError(
                    f"no Go2 odometry ({SPORT_STATE_TOPIC}) within {timeout_s:.0f} s: check "
                    "the network interface, the DDS domain and that the robot is in sport mode")
            self._sleep(0.02)
        self.origin = sample

    def pose(self) -> Pose:
        """The latest odometry in the map frame (origin: the pose at connect)."""
        sample = self.transport.odometry()
        if sample is None or self.origin is None:
            raise RuntimeError("the Go2 is not connected")
        return map_pose(sample, self.origin)

    def execute(self, action: Action) -> str:
        """Drive one discrete action to completion; returns why it ended (reached, timeout,
        stale_odometry, stop). Stops the robot before returning or raising."""
        if not self.connected or self.origin is None:
            raise RuntimeError("connect the Go2 before moving it")
        try:
            self.controller.start(action, self.pose(), self._clock())
            period = 1.0 / self.config.rate_hz
            while True:
                sample = self.transport.odometry()
                now = self._clock()
                pose = map_pose(sample, self.origin) if sample is not None else None
                age = now - sample.stamp if sample is not None else float("inf")
                command, done = self.controller.update(pose, age, now)
                if done:
                    break
                self.transport.move(command)
                self._sleep(period)
        except BaseException:
            self.stop()
            raise
        self.stop()
        if self.controller.reason not in ("reached", "stop"):
            log.warning("Go2 %s ended early: %s", Action.parse(action).name.lower(),
                        self.controller.reason)
        return self.controller.reason

    def stop(self) -> None:
        """Best effort: a failing stop is logged, never raised over the error that led here."""
        try:
            self.transport.stop()
        except Exception:  # noqa: BLE001 - stopping must not mask the original failure
            log.exception("Go2 stop failed")

    def disconnect(self) -> None:
        """Stop, then close the transport. Safe to call twice."""
        if not self.connected:
            return
        self.stop()
        self.transport.disconnect()
        self.connected = False

    def __enter__(self) -> Go2Robot:
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.disconnect()
