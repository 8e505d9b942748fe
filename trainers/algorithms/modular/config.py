"""Config of the modular learners (paper §2.2): per agent, its state abstraction and its modules."""

from __future__ import annotations

from typing import Any, Literal, Optional

from pydantic import Field, model_validator

from trainers.schema import AlgoConfig, StrictModel


class FeatureConfig(StrictModel):
    """One state variable: an observation entry, or the angle between two bearings, binned by `edges`."""

    obs: Optional[str] = Field(None, description="Observation entry to bin (see the game's OBS_NAMES).")
    angle: Optional[list[str]] = Field(None, description="Two bearing entries [a, b]: bins wrap(b - a).")
    edges: list[float] = Field(description="Ascending bin edges; k edges give k + 1 bins.")
    hidden_when: Optional[str] = Field(None, description="Entry that is 0 when the feature is unseen "
                                       "(an extra 'not seen' bin).")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.obs is None) == (self.angle is None):
            raise ValueError("give exactly one of 'obs' or 'angle'")
        return self

    def spec(self) -> dict[str, Any]:
        return self.model_dump(exclude_none=True)


class LearnerConfig(StrictModel):
    """A modular learner (paper §2.2): forward-model modules, reliability gate, module assignment."""

    state: list[FeatureConfig] = Field(description="State abstraction: the features, most significant first.")
    max_modules: int = Field(1, ge=1, description="Upper bound on learning modules; 1 = monolithic.")
    window: int = Field(10, ge=1, description="Transitions over which the gate compares module predictions.")
    selection: Literal["hard", "soft"] = Field("hard", description="hard: best module; soft: MOSAIC mix.")
    temperature: float = Field(1.0, gt=0, description="Temperature of the responsibilities, softmax(window "
                               "score / temperature), of soft selection and of act_on 'mixture' (1: the "
                               "posterior over the modules).")
    spawn_threshold: float = Field(0.1, gt=0, lt=1, description="A transition is unexplained when the best "
                                   "module's geometric-mean window likelihood is below this.")
    patience: int = Field(10, ge=1, description="Unexplained transitions (within patience_window) that "
                          "assign a new module.")
    patience_window: Optional[int] = Field(None, ge=1, description="Last transitions over which patience "
                                           "unexplained ones are counted (default: patience, i.e. in a row).")
    min_experience: float = Field(100.0, ge=0, description="Transitions every module must have learned "
                                  "before a new one may be assigned.")
    spawn_lock: Optional[int] = Field(None, ge=0, description="Transitions a newly assigned module stays "
                                      "selected before it must compete in the gate (default: window).")
    min_visits: float = Field(2.0, ge=0, description="Visits of (s, a) before its prediction counts in the fit.")
    gamma: float = Field(0.5, gt=0, le=1, description="Discount per simulated second (semi-Markov: "
                         "gamma ** duration).")
    prior: float = Field(1.0, gt=0, description="Dirichlet pseudo-count of the forward model's prior.")
    q_init: float = Field(0.0, description="Initial Q of unvisited (s, a); > 0 is optimism (exploration).")
    n_backups: int = Field(30, ge=0, description="Prioritized-sweeping Q backups per observed transition.")
    episode_backups: int = Field(1000, ge=0, description="Extra prioritized-sweeping backups between "
                                 "episodes (finishes propagating the episode's outcome).")
    epsilon: float = Field(0.1, ge=0, le=1, description="Random-action probability while training (of a "
                           "module with no experience; see epsilon_min).")
    epsilon_min: Optional[float] = Field(None, ge=0, le=1, description="If set, the exploration rate of "
                                         "the acting module decays with its experience n (transitions it "
                                         "learned): epsilon_min + (epsilon - epsilon_min) * h / (h + n), "
                                         "h = epsilon_halflife; a newly assigned module explores afresh.")
    epsilon_halflife: float = Field(2000.0, gt=0, description="Transitions of experience at which the "
                                    "exploration rate is half-way down to epsilon_min.")
    hold: int = Field(1, ge=1, description="Keep an action for up to this many env steps while the "
                      "abstract state stays the same (Asada's remedy for the state-action deviation "
                      "problem); the transition is observed when the state changes or the hold ends.")
    learn_by: Literal["step", "episode"] = Field("step", description="Which module learns a transition: "
                                                 "'step', the one the gate selected then (the paper's); "
                                                 "'episode', with several modules, the one whose model best "
                                                 "predicts the whole episode, at its end (hard selection; "
                                                 "see mas.modular_agent).")
    act_on: Literal["selected", "mixture"] = Field("selected", description="Hard selection: act greedily on "
                                                   "the selected module's Q ('selected', the paper's) or on "
                                                   "the Q of the modules weighted by their responsibilities, "
                                                   "softmax(window score / temperature) ('mixture': under "
                                                   "doubt, an action good in either situation; see "
                                                   "mas.modular_agent). Soft selection acts on the mixture.")
    clear_window_each_episode: bool = Field(False, description="Forget the gate window at each episode "
                                            "start (judge each episode afresh).")

    @model_validator(mode="after")
    def _window_holds_patience(self):
        if self.patience_window is not None and self.patience_window < self.patience:
            raise ValueError(f"patience_window ({self.patience_window}) must be >= patience ({self.patience})")
        if self.learn_by == "episode" and self.selection != "hard":
            raise ValueError("learn_by 'episode' needs selection 'hard' (soft selection trains every module "
                             "by its responsibility): set learn_by: step")
        return self

    def agent_kwargs(self) -> dict[str, Any]:
        return dict(max_modules=self.max_modules, window=self.window, selection=self.selection,
                    temperature=self.temperature, spawn_threshold=self.spawn_threshold, patience=self.patience,
                    patience_window=self.patience_window,
                    min_experience=self.min_experience, min_visits=self.min_visits, spawn_lock=self.spawn_lock,
                    learn_by=self.learn_by, act_on=self.act_on,
                    gamma=self.gamma,
                    prior=self.prior, q_init=self.q_init, n_backups=self.n_backups)


class ModularAlgoConfig(AlgoConfig):
    """Tabular modular learners for some of the game's agents."""

    name: Literal["modular"] = "modular"
    learners: dict[str, LearnerConfig] = Field(description="Agent name -> its learner; unlisted agents "
                                               "play action 0 (their script).")
    image_every: int = Field(0, ge=0, description="A top-view image of the episode every N trials "
                             "(TensorBoard train/episode, 12 views as the paper's Fig. 14); 0: none.")
