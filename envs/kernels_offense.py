"""One compiled call per 5-on-4 frame: the passer's macro action, every other robot's command and the
velocity limits of `World.step`, fused (`kernels.passer_command`, `kernels.offense_commands`,
`kernels.body_velocities`, called in the order the Python glue called them, so the results are theirs).

numba's dispatch costs ~0.06 µs per scalar argument and ~0.2 µs per array, so the game's own arrays
travel packed in two, and with them the scalars that change only at a decision, a kick or a replan:
`ints` = modes (9) | pass-and-go frames (5) | marks (3 × 2) | passer, macro kind, receiver, catcher,
idle ball mode, interceptor; `floats` = formation slots (5 × 2) | `kernels.offense_commands` constants
(K_N) | `World` limits (7) | the macro's target (x, y) | the interception point (x, y). The game keeps
views of the parts and writes the scalars when they change.
"""

from __future__ import annotations

from numba import njit

from envs.kernels import K_N, body_velocities, offense_commands, passer_command

N_ROBOTS, N_OFF = 9, 5
INT_MODES, INT_GO, INT_MARKS = 0, N_ROBOTS, N_ROBOTS + N_OFF
INT_PASSER = INT_MARKS + 6
INT_KIND, INT_R, INT_CATCHER, INT_IDLE, INT_ICPT = INT_PASSER + 1, INT_PASSER + 2, INT_PASSER + 3, INT_PASSER + 4, \
    INT_PASSER + 5
INT_N = INT_PASSER + 6
FLOAT_SLOTS, FLOAT_K, FLOAT_LIMITS = 0, 2 * N_OFF, 2 * N_OFF + K_N
FLOAT_AIM = FLOAT_LIMITS + 7
FLOAT_ICPT = FLOAT_AIM + 2
FLOAT_N = FLOAT_ICPT + 2


@njit("int64(float64[::1], float64[:, ::1], float64[:, ::1], int64[::1], float64[::1], boolean, boolean, int64, "
      "boolean, float64, float64, float64, float64, float64, float64)", cache=True)
def offense_frame(state, cmd, vel, ints, floats, in_region, last_touch, frame, ban, bx, by, bvx, bvy, bw, two):
    """This frame's commands (`cmd`), ball modes (`ints`' first 9) and next body velocities (`vel`);
    returns -1, with only the passer's row possibly written, when its dribble (kind 1) turns into a
    shot (the caller aims and calls again with kind 2), else 0."""
    modes = ints[INT_MODES:INT_GO]
    passer = ints[INT_PASSER]
    k = floats[FLOAT_K:FLOAT_LIMITS]
    if passer >= 0:
        kind = ints[INT_KIND]
        macro = kind == 1  # only the dribble reads the device's state
        mode = passer_command(state, cmd, k, passer, kind, ints[INT_R], floats[FLOAT_AIM], floats[FLOAT_AIM + 1], bx,
                              by, in_region and macro, last_touch and macro, two)
        if mode < 0:
            return -1
        modes[passer] = mode
    offense_commands(state, cmd, modes, floats[FLOAT_SLOTS:FLOAT_K].reshape((N_OFF, 2)), ints[INT_GO:INT_MARKS],
                     ints[INT_MARKS:INT_PASSER].reshape((3, 2)), k, passer, ints[INT_CATCHER], ints[INT_IDLE], frame,
                     ban, ints[INT_ICPT], floats[FLOAT_ICPT], floats[FLOAT_ICPT + 1], bx, by, bvx, bvy)
    body_velocities(state, cmd, vel, floats[FLOAT_LIMITS:FLOAT_AIM], bvx, bvy, bw)
    return 0
