"""Bulk read of body states and bulk write of forces between pymunk and numpy.

:class:`BodyIO` moves the ``[angle, x, y, vx, vy, omega]`` records of every body out of a
pymunk Space into one numpy array, and ``[fx, fy, torque]`` records back, with
:mod:`pymunk.batch`. The arrays are numpy-owned (numba dispatches fast on them) and
pymunk writes straight into them.

``pymunk.batch``'s public functions allocate a cffi struct and look up enum values on every
call (about 1 us each; the physics does five per control step). When the installed pymunk
exposes the same internals it uses itself (``pymunk._chipmunk_cffi`` and
``Space._space``), :class:`BodyIO` keeps that struct and calls the iterator directly
(about 0.3 us); it checks at construction that both paths give the same numbers and falls
back to the public functions otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pymunk
import pymunk.batch as pb

STATE_FIELDS = (pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
                | pb.BodyFields.ANGULAR_VELOCITY)  # fmt: skip
FORCE_FIELDS = pb.BodyFields.FORCE | pb.BodyFields.TORQUE


class BodyIO:
    """State and force records of every dynamic body of ``space`` (in insertion order).

    Args:
        space: The Space; its set of bodies must not change afterwards.
    """

    def __init__(self, space: pymunk.Space) -> None:
        self.space = space
        probe = pb.Buffer()
        pb.get_space_bodies(space, pb.BodyFields.ANGLE, probe)
        n_total = len(memoryview(probe.float_buf()).cast("d"))
        # one spare record of capacity stops pymunk from reallocating memory it does not own
        self._state_mem = np.zeros((n_total + 1) * 6)
        self.state = self._state_mem[: n_total * 6].reshape(n_total, 6)
        self._state_buf = pb.Buffer()
        self._state_buf.set_float_buf(self._state_mem)
        self.force = np.zeros((n_total, 3))
        self._force_buf = pb.Buffer()
        self._force_buf.set_float_buf(self.force)
        self._fast: tuple[Any, ...] | None = None
        self._public_read()
        if pb.ffi.cast("uintptr_t", self._state_buf._float_arr.arr) != self._state_mem.ctypes.data:
            raise RuntimeError("pymunk.batch reallocated the state buffer")
        self._fast = self._try_fast_path()

    # ------------------------------------------------------------------ paths
    def _public_read(self) -> np.ndarray:
        self._state_buf.clear()
        pb.get_space_bodies(self.space, STATE_FIELDS, self._state_buf)
        return self.state

    def _try_fast_path(self) -> tuple[Any, ...] | None:
        try:
            from pymunk._chipmunk_cffi import ffi, lib

            get = ffi.new("pmBatchedData *")
            get.fields = STATE_FIELDS.value
            get.floatArray = self._state_buf._float_arr
            get.intArray = self._state_buf._int_arr
            put = ffi.new("pmBatchedData *")
            put.fields = FORCE_FIELDS.value
            put.floatArray = self._force_buf._float_arr
            put.intArray = self._force_buf._int_arr
            fast = (lib.cpSpaceEachBody, self.space._space,
                    ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched"),
                    ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched"), get, put,
                    self._state_buf._float_arr, self._force_buf._float_arr)  # fmt: skip
        except (ImportError, AttributeError, TypeError):
            return None
        reference = self._public_read().copy()
        self._fast = fast
        same = np.array_equal(self.read(), reference)
        self._fast = None
        return fast if same else None

    # ------------------------------------------------------------------ API
    def read(self) -> np.ndarray:
        """(N_total, 6) records ``[angle, x, y, vx, vy, omega]`` of every body (a shared view)."""
        if self._fast is None:
            return self._public_read()
        each, space, get_fn, _, get, _, state_arr, _ = self._fast
        state_arr.num = 0
        each(space, get_fn, get)
        return self.state

    def write_forces(self) -> None:
        """Apply :attr:`force` records ``[fx, fy, torque]`` (world frame) to every body."""
        if self._fast is None:
            pb.set_space_bodies(self.space, FORCE_FIELDS, self._force_buf)
            return
        each, space, _, set_fn, _, put, _, force_arr = self._fast
        num = force_arr.num
        force_arr.num = 0  # the setter walks the array from its start
        each(space, set_fn, put)
        force_arr.num = num
