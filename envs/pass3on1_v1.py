"""Version 1 of the 3-on-1 passing game: v0's rules, with the simulator's free parameters as options.

The paper does not publish its simulator's parameters, and v0 set them by hand. v1 makes them options,
each valid within a physical range for Middle Size League robots of about 2005, so that a declared
calibration can fit them. The defaults are the values the calibration chose (docs/calibration.md, its
table in docs/calibration/pass3on1_v1/); given v0's values (in parentheses), v1 plays exactly as v0.

Calibratable options (a value outside its range raises ValueError naming the option and the range)
    `passer_speed`       [1, 3] m/s   the passer's top translation speed (v0: 1.5). A primitive
                                      action's (xd, yd) is clipped to it; a macro action drives at it.
    `interceptor_speed`  [1, 3] m/s   the interceptor's top speed (1.625; v0: 1.5), also what its
                                      interception point assumes it can reach.
    `receiver_speed`     [1, 3] m/s   each receiver's top speed (v0: 1.5).
    `kick_speed`         [3, 8] m/s   the ball's speed right after a kick, to which the kicker's own
                                      forward speed is added (v0: 5).
    `block_fraction`     [0.1, 0.9]   where the interceptor blocks a pass way: this fraction of the
                                      way from the ball to the receiver it blocks (0.25; v0: 0.35).

Everything else (scene, agents, observations, actions, rewards, end, infos, reset options and the
other construction options) is v0's, documented below.

"""

from __future__ import annotations

from dataclasses import dataclass

from envs import pass3on1
from envs.options import free
from envs.pass3on1 import Pass3on1Env, Pass3on1Options

V0 = Pass3on1Options


@dataclass(frozen=True)
class Pass3on1V1Options(Pass3on1Options):
    passer_speed: float = free(V0.passer_speed, 1.0, 3.0, "m/s")
    interceptor_speed: float = free(1.625, 1.0, 3.0, "m/s")
    receiver_speed: float = free(V0.receiver_speed, 1.0, 3.0, "m/s")
    kick_speed: float = free(V0.kick_speed, 3.0, 8.0, "m/s")
    block_fraction: float = free(0.25, 0.1, 0.9)


class Pass3on1V1Env(Pass3on1Env):
    Options = Pass3on1V1Options


def parallel_env(**options) -> Pass3on1V1Env:
    """The 3-on-1 game, version 1, as a PettingZoo ParallelEnv; see the module docstring for options."""
    return Pass3on1V1Env(**options)


if __doc__ and pass3on1.__doc__:  # (python -OO strips docstrings)
    __doc__ += "v0's documentation:\n\n" + pass3on1.__doc__
