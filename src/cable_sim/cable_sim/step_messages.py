"""The plant node's outputs: every per-step message (and /tf, with the odometry) as one fixed-shape buffer
(:class:`sanm_common.wire.Outgoing`) built at start-up and refilled from the
plant each step, and /run_status. Used by :mod:`cable_sim.plant_node`.

Every float of the per-step messages is gathered from one source vector
``src = [y | T | xq | vq | quaternions of R0, R_1..n | body velocities of
payload, 1..n | T_min | d | impulses]`` with index arrays made once.
"""
from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from sanm_common import conversions as cv
from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.so3 import rotate_t_to, rots_to_quats
from sanm_common.jit import COMPILED
from sanm_common.wire import Outgoing
from sanm_common.wire_kernels import Scatter
from sanm_msgs.msg import Disturbances as DisturbancesMsg
from sanm_msgs.msg import RunStatus, SystemState

from .message_kernel import fill_step
from .markers import MarkerWriter
from .markers import prototype as markers_prototype
from .markers import reference_path
from .tf_frames import TfWriter
from .tf_frames import prototype as tf_prototype
from .plant import Plant
from .run_config import PlantRunConfig
from .state import offsets, state_size

#: fill the per-step messages in one compiled call where numba runs (False: the readable
#: fill_readable always; tests compare them)
FILL_COMPILED = True


class StepMessages:
    """The publishers of the plant node ``node`` and the buffers that feed them;
    ``params`` the run's parameters (the scenario's name for /run_status). Its
    ``controller`` is what the plant was told ("" when nothing) until the plant node sets
    the run's, that of the payload controller (sanm_common.run_params)."""

    def __init__(self, node, plant: Plant, cfg: PlantRunConfig, qos, params: dict):
        from sanm_common.run_params import told
        self.plant, self.cfg = plant, cfg
        self.scenario = str(params.get("scenario", {}).get("name", "unnamed"))
        self.controller = told(params, runs=False)
        n = self.n = plant.params.n
        hdr = {"sec": "header.stamp.sec", "nsec": "header.stamp.nanosec"}
        self.o_clock = Outgoing(node, Clock, topics.CLOCK, qos, proto.clock())
        self.w_clock = self.o_clock.scalars("clock.sec", "clock.nanosec")
        st = Outgoing(node, SystemState, topics.SYSTEM_STATE, qos, proto.system_state(n))
        self.o_state = st
        # the order of the float vector assembled in publish
        self.w_state = st.floats(x0="payload_pose.position", quat0="payload_pose.orientation",
                                 v0="payload_twist.linear", W0="payload_twist.angular",
                                 q="cables[*].q", w="cables[*].omega", T="cables[*].tension",
                                 xq="quadrotors[*].position", vq="quadrotors[*].velocity",
                                 quat="quadrotors[*].orientation", W="quadrotors[*].angular_velocity",
                                 min_tension="min_tension", d="cables[*].length", impulse="cables[*].impulse")
        self.w_state_s = st.scalars(hdr["sec"], hdr["nsec"], "step", "slack",
                                    *[f"cables[{i}].taut" for i in range(n)])
        self.o_dist = Outgoing(node, DisturbancesMsg, topics.DISTURBANCES, qos, proto.disturbances(n))
        self.w_dist = self.o_dist.floats(payload_force="payload_force", payload_moment="payload_moment",
                                         quad_force="quad_force[*]", quad_moment="quad_moment[*]",
                                         phi_x="phi_x", phi_r="phi_r")
        self.w_dist_s = self.o_dist.scalars(hdr["sec"], hdr["nsec"], "step")
        self.pub_status = node.create_publisher(RunStatus, topics.RUN_STATUS, qos)
        self.token = ""                        # the plant's beacon token, on every status (the node sets it)

        def odom(topic, child):
            return Outgoing(node, Odometry, topic, qos, proto.odometry(child))
        odom_fields = {"pose": "pose.pose", "lin": "twist.twist.linear", "ang": "twist.twist.angular"}
        self.o_odom0 = odom(topics.PAYLOAD_ODOM, "payload")
        self.o_odom = [odom(topics.quad_odom(i + 1), f"quad{i + 1}") for i in range(n)]
        self.w_odom = self.o_odom0.floats(**odom_fields)
        self.w_odom_s = self.o_odom0.scalars(hdr["sec"], hdr["nsec"])
        self.w_odoms = [o.floats(**odom_fields) for o in self.o_odom]
        self.w_odoms_s = [o.scalars(hdr["sec"], hdr["nsec"]) for o in self.o_odom]
        self.o_markers = Outgoing(node, MarkerArray, topics.MARKERS, qos,
                                  markers_prototype(plant.params.rho, reference_path(params, cfg.duration)))
        self.w_markers = MarkerWriter(self.o_markers, plant.params.rho)
        from tf2_msgs.msg import TFMessage
        self.o_tf = Outgoing(node, TFMessage, topics.TF, qos, tf_prototype(n))
        self.w_tf = TfWriter(self.o_tf, n)
        S = state_size(n)                                # the flat state (cable_sim.state)
        off = offsets(n)
        ix = {"y": np.arange(S)}
        pos = S
        for name, size in (("T", n), ("xq", 3 * n), ("vq", 3 * n), ("quat", 4 * (n + 1)),
                           ("vb", 3 * (n + 1)), ("tmin", 1), ("d", n), ("imp", n)):
            ix[name] = np.arange(pos, pos + size)
            pos += size
        yr = lambda key: np.arange(S)[off[key]]          # noqa: E731
        quat = ix["quat"].reshape(n + 1, 4)
        vb = ix["vb"].reshape(n + 1, 3)
        xq, vq = ix["xq"].reshape(n, 3), ix["vq"].reshape(n, 3)
        W = yr("W").reshape(n, 3)
        self._ix_state = np.concatenate((yr("x0"), quat[0], yr("v0"), yr("W0"), yr("q"), yr("w"), ix["T"],
                                         ix["xq"], ix["vq"], quat[1:].ravel(), yr("W"), ix["tmin"],
                                         ix["d"], ix["imp"]))
        self._ix_odom0 = np.concatenate((yr("x0"), quat[0], vb[0], yr("W0")))
        self._ix_odom = [np.concatenate((xq[i], quat[1 + i], vb[1 + i], W[i])) for i in range(n)]
        self._ix_tf = np.concatenate([ix[:7] for ix in [self._ix_odom0] + self._ix_odom])   # the odometry poses
        self._oR = off["R"]
        self._quats = np.empty((n + 1, 4))
        self._vb = np.empty((n + 1, 3))
        self._rots = np.empty((n + 1, 3, 3))
        self._vel = np.empty((n + 1, 3))
        #: the compiled fill's arguments (cable_sim.message_kernel.fill_step), or None: numba off
        self._fill_args = self._compiled_fill_args(pos) if COMPILED and FILL_COMPILED else None

    def _compiled_fill_args(self, src_size: int) -> tuple:
        """The fixed arguments of message_kernel.fill_step (views of the buffers, indices,
        plans), and a warm-up call on copies of the buffers (compiled / loaded now, not at
        the run's first step)."""
        n, st, dm = self.n, self.o_state, self.o_dist
        self._src = np.empty(src_size)
        self._ints = np.zeros(4 + n, np.int64)
        u8 = lambda buf: np.frombuffer(buf, np.uint8)      # noqa: E731
        bufs = lambda: ([st.buf, dm.buf] + [o.buf for o in self.o_odom])   # noqa: E731

        def args(b):
            return (tuple((self._rots, self._quats, self._vb, self._src)),
                    tuple(Scatter(self.w_state.view(b[0]), self._ix_state, self.w_state.index, u8(b[0]),
                                  self.w_state_s.int_plan)),
                    tuple(Scatter(tuple(w.view(o) for w, o in zip(self.w_odoms, b[2:])), np.stack(self._ix_odom),
                                  np.stack([w.index for w in self.w_odoms]), tuple(u8(o) for o in b[2:]),
                                  self.w_odoms_s[0].int_plan)),
                    tuple(Scatter(self.w_dist.view(b[1]), np.arange(self.w_dist.index.size), self.w_dist.index,
                                  u8(b[1]), self.w_dist_s.int_plan)))
        assert all(np.array_equal(w.int_plan, self.w_odoms_s[0].int_plan) for w in self.w_odoms_s)
        pl = self.plant
        self._R_ix = np.arange(state_size(n))[self._oR]
        z3, z = np.zeros((n, 3)), np.zeros(n)
        self._d, self._imp = np.zeros(n), np.zeros(n)
        warm = (pl.state_vector, self._R_ix, z3, z, z3, 0.0, self._d, self._imp, np.zeros(self.w_dist.index.size))
        fill_step(warm, self._ints, *args([bytearray(b) for b in bufs()]))
        return args(bufs())

    def ready(self) -> bool:
        """Every expected consumer is there: ``sim.min_state_subscribers`` on
        /system_state and, with ``sim.wait_for_vehicles``, one on each /quad<i>/odom."""
        if self.o_state.get_subscription_count() < self.cfg.min_state_subscribers:
            return False
        return not self.cfg.wait_for_vehicles or all(p.get_subscription_count() >= 1 for p in self.o_odom)

    def publish(self, k: int) -> dict:
        """Publish the state of step ``k`` (and the decimated views); the plant's
        :meth:`~cable_sim.plant.Plant.outputs_view` it was made of."""
        pl = self.plant
        out = pl.outputs_view()
        y = pl.state_view
        ns = int(round(pl.t * 1e9))
        sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
        if self._fill_args is not None:
            ints = self._ints
            ints[0], ints[1], ints[2], ints[3] = sec, nsec, k, out["slack"]
            ints[4:] = out["taut"]
            # (copies into work arrays: the plant hands out read-only parameter arrays or its own
            # buffers, and numba would compile one kernel for each kind)
            d, imp = self._d, self._imp
            d[:], imp[:] = out["lengths"], out["impulses"]
            fill_step((y, self._R_ix, out["quad_velocities"], out["tensions"], out["quad_positions"],
                       out["min_tension_step"], d, imp, out["disturbances_flat"]), ints, *self._fill_args)
            src = self._src
        else:
            src = self.fill_readable(k, out, y, sec, nsec)
        self.send(k, sec, nsec, y, src, out["quad_positions"], out["taut"])
        return out

    def send(self, k: int, sec: int, nsec: int, y: np.ndarray, src: np.ndarray, xq: np.ndarray,
             taut: np.ndarray) -> None:
        """Publish step ``k``'s messages once filled (the state ``y``, the source vector
        ``src`` and the work arrays as the fill left them; ``xq`` (n, 3) [m] the quadrotors'
        positions, ``taut`` (n,) bool), with the decimated views of this step."""
        cfg = self.cfg
        rots = self._rots
        self.o_state.publish()
        # the controllers' inputs first, then what only the recorder takes
        for o in self.o_odom:
            o.publish()
        self.o_dist.publish()
        if cfg.decimation.clock and k % cfg.decimation.clock == 0:
            self.w_clock.write(self.o_clock.buf, sec, nsec)
            self.o_clock.publish()
        if cfg.decimation.odometry and k % cfg.decimation.odometry == 0:
            o = self.o_odom0
            self.w_odom.write_flat(o.buf, src[self._ix_odom0])
            self.w_odom_s.write(o.buf, sec, nsec)
            o.publish()
            self.w_tf.fill(sec, nsec, src[self._ix_tf])
            self.o_tf.publish()
        if cfg.decimation.marker and k % cfg.decimation.marker == 0:
            self.w_markers.fill(sec, nsec, y[0:3], self._quats[0], rots[0], xq, self._quats[1:], rots[1:], ~taut)
            self.o_markers.publish()

    def wire_arguments(self) -> tuple | None:
        """message_kernel.fill_step's fixed arguments for cable_sim.node_kernel.node_step
        (``(ints, R_ix, d, imp)`` of an all-taut plant: d its cable lengths, imp zeros; then
        the work arrays and Scatter tuples), or None: the compiled fill is off."""
        if self._fill_args is None:
            return None
        n = self.n
        return (self._ints, self._R_ix, np.array(self.plant.params.l, dtype=float), np.zeros(n)), self._fill_args

    @property
    def source(self) -> np.ndarray:
        """The source vector of the compiled fill (message_kernel.fill_step's ``src``)."""
        return self._src

    def fill_readable(self, k: int, out: dict, y: np.ndarray, sec: int, nsec: int) -> np.ndarray:
        """The per-step messages' floats and stamps in numpy (the readable twin of
        message_kernel.fill_step); the source vector, with the rotations and quaternions
        in their work arrays."""
        n = self.n
        rots, vel = self._rots, self._vel
        rots[0] = y[6:15].reshape(3, 3)
        rots[1:] = y[self._oR].reshape(n, 3, 3)
        vel[0] = y[3:6]
        vel[1:] = out["quad_velocities"]
        rots_to_quats(rots, self._quats)
        rotate_t_to(rots, vel, self._vb)          # twist of nav_msgs/Odometry: child (body) frame
        src = np.concatenate((y, out["tensions"], out["quad_positions"].ravel(), vel[1:].ravel(),
                              self._quats.ravel(), self._vb.ravel(), (out["min_tension_step"],),
                              out["lengths"], out["impulses"]))
        st = self.o_state
        self.w_state.write_flat(st.buf, src[self._ix_state])
        self.w_state_s.write(st.buf, sec, nsec, k, bool(out["slack"]), *out["taut"].tolist())
        for o, w, ws, ix in zip(self.o_odom, self.w_odoms, self.w_odoms_s, self._ix_odom):
            w.write_flat(o.buf, src[ix])
            ws.write(o.buf, sec, nsec)
        dm = self.o_dist
        self.w_dist.write_flat(dm.buf, out["disturbances_flat"])    # Dx0, DR0, Dxi, DRi, phi_x, phi_R
        self.w_dist_s.write(dm.buf, sec, nsec, k)
        return src

    def status(self, k: int, state: int, rtf: float, rejected: int, message: str, out: dict | None = None) -> None:
        """/run_status at step ``k``: ``state`` (RunStatus.STATE_*), ``rtf`` the real-time
        factor, ``out`` the plant's outputs (fresh ones when None)."""
        out = out or self.plant.outputs()
        t = self.plant.t
        m = RunStatus(step=k, state=state, scenario=self.scenario, controller=self.controller,
                      sim_time=t, duration=self.cfg.duration, real_time_factor=rtf,
                      min_tension=float(out["min_tension_run"]), slack_seen=bool(out["slack_ever"]),
                      slack_episodes=int(out["slack_episodes"]), slack_time=float(out["slack_time"]),
                      max_impulse=float(out["max_impulse"]), rejected_commands=rejected, message=message)
        m.header.stamp = cv.stamp(t)
        m.header.frame_id = self.token        # who says so (sanm_common.run_end.RunEnd.from_the_plant)
        self.pub_status.publish(m)
