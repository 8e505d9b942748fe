"""One compiled call per 5-on-4 frame: the passer's macro action, every other robot's command and the
velocity limits of `World.step`, fused (`kernels.passer_command`, `kernels.offense_commands`,
`kernels.body_velocities`, called in the order the Python glue called them, so the results are theirs).

numba's dispatch costs ~0.1 µs per argument (arrays more), so the game's own arrays travel packed in
two: `ints` = modes (9) | pass-and-go frames (5) | marks (3 × 2), `floats` = formation slots (5 × 2) |
`kernels.offense_commands` constants (K_N) | `World` limits (7); the game keeps views of the parts.
"""

from __future__ import annotations

from numba import njit

from envs.kernels import K_N, body_velocities, offense_commands, passer_command

N_ROBOTS, N_OFF = 9, 5
INT_MODES, INT_GO, INT_MARKS, INT_N = 0, N_ROBOTS, N_ROBOTS + N_OFF, N_ROBOTS + N_OFF + 6
FLOAT_SLOTS, FLOAT_K, FLOAT_LIMITS = 0, 2 * N_OFF, 2 * N_OFF + K_N
FLOAT_N = FLOAT_LIMITS + 7


@njit("int64(float64[::1], float64[:, ::1], float64[:, ::1], int64[::1], float64[::1], int64, int64, int64, "
      "float64, float64, boolean, boolean, int64, int64, int64, boolean, int64, float64, float64, float64, "
      "float64, float64, float64, float64, float64)", cache=True)
def offense_frame(state, cmd, vel, ints, floats, passer, kind, r, tx, ty, in_region, last_touch, catcher,
                  idle_mode, frame, ban, interceptor, itx, ity, bx, by, bvx, bvy, bw, two):
    """This frame's commands (`cmd`), ball modes (`ints`' first 9) and next body velocities (`vel`);
    returns -1, with only the passer's row possibly written, when its dribble (kind 1) turns into a
    shot (the caller aims and calls again with kind 2), else 0."""
    modes = ints[INT_MODES:INT_GO]
    k = floats[FLOAT_K:FLOAT_LIMITS]
    if passer >= 0:
        mode = passer_command(state, cmd, k, passer, kind, r, tx, ty, bx, by, in_region, last_touch, two)
        if mode < 0:
            return -1
        modes[passer] = mode
    offense_commands(state, cmd, modes, floats[FLOAT_SLOTS:FLOAT_K].reshape((N_OFF, 2)), ints[INT_GO:INT_MARKS],
                     ints[INT_MARKS:INT_N].reshape((3, 2)), k, passer, catcher, idle_mode, frame, ban, interceptor,
                     itx, ity, bx, by, bvx, bvy)
    body_velocities(state, cmd, vel, floats[FLOAT_LIMITS:FLOAT_N], bvx, bvy, bw)
    return 0
