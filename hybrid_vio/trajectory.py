"""The one trajectory value type shared by readers, the simulator, metrics and the CLI.

A ``Trajectory`` is a time-sorted sequence of poses ``T_w_b`` (or ``T_w_c`` where a format
stores camera poses; ``frame`` says which). Timestamps are int64 ns; quaternions are unit,
stored ``x y z w`` (scipy and TUM order; the name says so). Pure value: no I/O here.

Stamps are strictly increasing, except in a trajectory read from a peer's file that repeats a
stamp (TUM RGB-D's fr2_desk ground truth does): ``repeated_stamps_ok`` keeps every pose as evo
keeps it (evo's PoseTrajectory3D takes the file as it is; its association then picks among the
repeats by its nearest-stamp rule), and ``notes`` says so. Time never goes back.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hybrid_vio.errors import InputError


@dataclass(frozen=True)
class Trajectory:
    t_ns: np.ndarray  # int64 [N], strictly increasing (non-decreasing if repeated_stamps_ok)
    p_w: np.ndarray  # float64 [N, 3], position of the tracked frame in the world, m
    q_w_xyzw: np.ndarray  # float64 [N, 4], orientation of the tracked frame in the world
    frame: str = "b"  # the tracked frame: "b" body/IMU, "c0" camera
    source: str = "<memory>"  # file or producer, named in error messages
    v_w: np.ndarray | None = field(default=None)  # float64 [N, 3] m/s, when known
    repeated_stamps_ok: bool = False  # equal neighbouring stamps kept (a peer's file), see the module doc
    notes: tuple[str, ...] = ()  # recoverable oddities of the source, shown as warnings by the evaluation

    def __post_init__(self) -> None:
        t = np.asarray(self.t_ns)
        p = np.asarray(self.p_w, dtype=np.float64)
        q = np.asarray(self.q_w_xyzw, dtype=np.float64)
        if t.ndim != 1 or t.dtype.kind not in "iu":
            raise InputError(f"{self.source}: timestamps must be a 1-D integer (ns) array, got {t.dtype} {t.shape}")
        n = t.shape[0]
        if p.shape != (n, 3) or q.shape != (n, 4):
            raise InputError(f"{self.source}: expected positions [{n}, 3] and quaternions [{n}, 4], got {p.shape} and {q.shape}")
        if not (np.isfinite(p).all() and np.isfinite(q).all()):
            bad = int(np.flatnonzero(~(np.isfinite(p).all(1) & np.isfinite(q).all(1)))[0])
            raise InputError(f"{self.source}: pose {bad} (t = {int(t[bad])} ns) is not finite")
        norms = np.linalg.norm(q, axis=1)
        if n and np.abs(norms - 1.0).max() > 1e-3:
            bad = int(np.argmax(np.abs(norms - 1.0)))
            raise InputError(f"{self.source}: quaternion {bad} (t = {int(t[bad])} ns) has norm {norms[bad]:.6f}, not 1")
        bad_step = np.diff(t) < 0 if self.repeated_stamps_ok else np.diff(t) <= 0
        if n > 1 and bad_step.any():
            bad = int(np.flatnonzero(bad_step)[0]) + 1
            rule = "non-decreasing" if self.repeated_stamps_ok else "strictly increasing"
            raise InputError(f"{self.source}: timestamps not {rule} at pose {bad} ({int(t[bad - 1])} ns then {int(t[bad])} ns)")
        object.__setattr__(self, "t_ns", t.astype(np.int64))
        object.__setattr__(self, "p_w", p)
        object.__setattr__(self, "q_w_xyzw", q / norms[:, None] if n else q)

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def t_s(self) -> np.ndarray:
        return self.t_ns.astype(np.float64) * 1e-9

    def path_length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.p_w, axis=0), axis=1).sum()) if len(self) > 1 else 0.0

    def matrices(self) -> np.ndarray:
        """[N, 4, 4] homogeneous T_w_frame."""
        from scipy.spatial.transform import Rotation

        T = np.tile(np.eye(4), (len(self), 1, 1))
        T[:, :3, :3] = Rotation.from_quat(self.q_w_xyzw).as_matrix()
        T[:, :3, 3] = self.p_w
        return T

    def subset(self, index: np.ndarray) -> Trajectory:
        return Trajectory(
            self.t_ns[index],
            self.p_w[index],
            self.q_w_xyzw[index],
            self.frame,
            self.source,
            None if self.v_w is None else self.v_w[index],
            self.repeated_stamps_ok,
            self.notes,
        )
