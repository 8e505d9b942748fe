"""Version 1 of the 5-on-4 game: v0's rules, with the simulator's free parameters as options.

The paper does not publish its simulator's parameters, and v0 set them by hand. v1 makes them options,
each valid within a physical range for Middle Size League robots of about 2005, so that a declared
calibration can fit them, and adds the paper's own shooting rule ("shoot the ball to the goal if
possible") beside v0's. The defaults are the values the calibration chose (docs/calibration.md, its table
in docs/calibration/offense5on4_v1/); given v0's values (in parentheses), v1 plays exactly as v0.

Calibratable options (a value outside its range raises ValueError naming the option and the range)
    `offense_speed`        [1, 3] m/s   the attackers' top translation speed (v0: 1.5).
    `defense_speed`        [1, 3] m/s   the defenders' top speed (1.0; v0: 1.5), also what the interceptor's
                                        interception point assumes it can reach.
    `dribble_speed_ratio`  [0.5, 1]     a dribbler's speed over its top speed (v0: 0.9).
    `kick_speed`           [3, 8] m/s   the ball's speed right after a kick, to which the kicker's own
                                        forward speed is added (4.0; v0: 5); passes lead their receiver by
                                        its flight time at this speed.
    `mark_gap`             [0.5, 2] m   how far from its receiver a blocking defender stands, toward
                                        the blue goal (1.4; v0: 0.8).
    `shot_noise`           [0.02, 0.2] rad  std of a shot's aim error (v0: 0.08); real kickers never
                                        aim exactly.
    `shoot_distance`       [2, 8] m     a dribbler this close to the goal centre shoots (v0: 4).
    `shot_rule`            when a dribbler farther out shoots, within `shot_range` of the goal centre:
        "range"       (v0) when a defender comes within `dribble_stop_distance` of it;
        "clear_line"  as soon as a shot is clear: the shot line to one of the 5 aim points of the mouth
                      (`formation.open_goal_point`) passes at least `clear_line_gap` m from every other
                      robot's centre. It then shoots at that point, as v0 does.
    `shot_range`           [2, 18] m, or None (anywhere on the field) (14.0; v0: 10).
    `dribble_stop_distance` [0.5, 3] m  the pressure of the "range" rule (v0: 1.5); given with
                                        "clear_line" it raises ValueError.
    `clear_line_gap`       [0.4, 1.5] m the clearance of the "clear_line" rule (default 0.6: a robot's
                                        radius plus the ball's and a quarter metre); given with "range"
                                        it raises ValueError.

Everything else (scene, agents, observations, actions, rewards, end, infos, reset options and the
other construction options) is v0's, documented below.

"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from envs import offense5on4
from envs.offense5on4 import Offense5on4Env, Offense5on4Options
from envs.options import free

V0 = Offense5on4Options


@dataclass(frozen=True)
class Offense5on4V1Options(Offense5on4Options):
    offense_speed: float = free(V0.offense_speed, 1.0, 3.0, "m/s")
    defense_speed: float = free(1.0, 1.0, 3.0, "m/s")
    dribble_speed_ratio: float = free(V0.dribble_speed_ratio, 0.5, 1.0)
    kick_speed: float = free(4.0, 3.0, 8.0, "m/s")
    mark_gap: float = free(1.4, 0.5, 2.0, "m")
    shot_noise: float = free(V0.shot_noise, 0.02, 0.2, "rad")
    shoot_distance: float = free(V0.shoot_distance, 2.0, 8.0, "m")
    shot_rule: Literal["range", "clear_line"] = V0.shot_rule
    shot_range: float | None = free(14.0, 2.0, 18.0, "m")
    dribble_stop_distance: float = free(V0.dribble_stop_distance, 0.5, 3.0, "m")
    clear_line_gap: float = free(0.6, 0.4, 1.5, "m")

    def inapplicable(self) -> dict[str, str]:
        if self.shot_rule == "range":
            return {"clear_line_gap": "shot_rule='clear_line'"}
        return {"dribble_stop_distance": "shot_rule='range'"}


class Offense5on4V1Env(Offense5on4Env):
    Options = Offense5on4V1Options


def parallel_env(**options) -> Offense5on4V1Env:
    """The 5-on-4 game, version 1, as a PettingZoo ParallelEnv; see the module docstring for options."""
    return Offense5on4V1Env(**options)


if __doc__ and offense5on4.__doc__:  # (python -OO strips docstrings)
    __doc__ += "v0's documentation:\n\n" + offense5on4.__doc__
