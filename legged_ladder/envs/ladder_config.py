"""Configs of the paper's ladder teacher tasks (``ladder_teacher`` with the hook, ``ladder_teacher_ball``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from legged_ladder.envs.base_config import (
    AssetSection,
    DomainRandSection,
    EnvSection,
    IPOAlgorithmCfg,
    LeggedEnvCfg,
    NoiseSection,
    RewardScales,
    RewardsSection,
    TeacherModelCfg,
    TrainCfg,
)
from legged_ladder.robots import anymal_d
from legged_ladder.terrain.generator import TerrainSection


@dataclass
class ConstraintsSection:
    """Joint limits whose violations are the IPO constraint costs (extras["costs"], one column each).

    The soft position ranges are ``anymal_d.SOFT_JOINT_POS_*_RAD`` (HAA, HFE, KFE of the left legs; right
    legs mirror HAA), where their assumption is explained.
    """

    joint_pos_lower_rad: tuple[float, float, float] = anymal_d.SOFT_JOINT_POS_LOWER_RAD
    joint_pos_upper_rad: tuple[float, float, float] = anymal_d.SOFT_JOINT_POS_UPPER_RAD
    joint_vel_limit_rad_s: float = anymal_d.VELOCITY_LIMIT_RAD_S  # the drive's
    joint_torque_limit_nm: float = anymal_d.TORQUE_LIMIT_NM  # commanded PD torque beyond the drive's peak


@dataclass
class LadderDomainRand(DomainRandSection):
    resume_previous_state_prob: float = 0.5  # paper: 50% of resets start from a state of the last episode
    resume_lin_vel_noise_m_s: float = 0.2
    resume_joint_vel_noise_rad_s: float = 1.0


@dataclass
class LadderRewardScales(RewardScales):
    joint_limits: float = 0.0  # PPO baseline only: penalty on the summed constraint costs (IPO: 0)
    # Not in Table I: -5 per tip-over (x 0.02 s). Without it, lunging toward the goal and falling earns ~2.8x
    # the discounted return of standing still, and the teacher settles there (docs/TRAINING_LOG.md);
    # termination=0 gives the paper's reward set
    termination: float = -250.0


@dataclass
class LadderRewardsSection(RewardsSection):
    # ours (docs/CLIMBING_ANALYSIS.md E4): the tip-over term's scale on ladder worlds, which then replaces
    # scales.termination there (rough worlds keep it); None: scales.termination on every world. The -5 per
    # tip-over was set against lunging on rough ground from scratch; on a steep ladder it prices every trial step
    # above the hang the trained teachers settle into (docs/TRAINING_LOG.md, 2026-12-24, fourth session)
    termination_on_ladders: float | None = None


@dataclass
class LadderStartSection:
    """Reverse-curriculum starts (ours; docs/CLIMBING_ANALYSIS.md E3, after Florensa et al. 2017): a share of the
    fresh resets of ladder worlds with risers put the robot on the staircase instead of before it, at a
    uniform point between "front feet on the first tread" and "hind feet on the platform", base pitched
    along the steps and each foot on its tread (sagittal leg IK). Their episodes move no curriculum level
    and log their goal rate apart (Metrics/goal_reached_ladder_start). Every run since iteration 509 of the
    committed teacher used prob 0.3, and its first ladder goals came with it (docs/TRAINING_LOG.md; not ablated).
    ``open_prob`` does the same on open ladders with rung starts (``Metrics/goal_reached_ladder_rung_start``
    apart as well), ``trap_prob`` on open ladders with trap starts (the front feet under rung 1,
    ``Metrics/goal_reached_ladder_trap_start``), ``bank_prob`` on any ladder world from the recorded states of a start
    bank (``Metrics/goal_reached_ladder_bank_start``). prob = open_prob = trap_prob = bank_prob = 0: every episode
    starts before the ladder, as in the paper."""

    prob: float = 0.3
    yaw_deg: float = 5.0  # heading +- this about the climbing direction
    pitch_fraction: float = 0.6  # base pitch: this share of the slope between hind and front footholds
    max_pitch_deg: float = 35.0
    edge_margin_m: float = 0.05  # feet are kept this far past a tread's near edge
    riser_gap_m: float = 0.12  # and this far before the next riser (the shank leans toward it)
    foot_clearance_m: float = 0.005  # sole above its tread at spawn
    # rung starts on open ladders (LadderEnv.rung_starts: hind feet on a rung, front feet a body length of
    # rungs higher): this share of the fresh resets of open ladder worlds of 2 rungs or more. 0 (every run up
    # to iteration 3585): none; the iteration-3585 teacher falls off or stalls from them (docs/TRAINING_LOG.md)
    open_prob: float = 0.0
    rung_pitch_fraction: float = 1.0  # base pitch: this share of the slope between hind and front footholds
    rung_max_pitch_deg: float = 80.0  # (feet within 3 cm of their holds up to 90 deg; termination at 100)
    # only ladders up to this angle: held at the start's joint targets the robot slides 0.35-0.5 m down a
    # 30-45 deg ladder in 0.5 s and drops 0.7-0.9 m off a 60-90 deg one (the feet rest on the rungs' tops,
    # the hooks do not hang on them), a fall no policy can catch
    rung_max_theta_deg: float = 50.0
    # where the feet hold their rungs: "sole" (the sole just above the rung's top, as a ball foot stands) or
    # "pocket" (hook feet: the pocket centred on the rung axis, the claw around the rung, on rungs that fit the
    # pocket with pocket_clearance_m to spare; wider rungs by the sole). Held at the start's joint targets for
    # 0.5 s, pocket-held hind feet stay within 2 cm of their rungs on 30-90 deg ladders (the legs fold and the
    # robot hangs on its hind hooks; the front feet come off beyond 30 deg), sole-held ones slide 8-36 cm.
    # Pocket holds are taken at any angle: rung_max_theta_deg limits the sole-held starts only
    rung_hold: str = "sole"
    pocket_clearance_m: float = 0.001
    # the ladders of rung starts: None, the world's own (its curriculum level's); a progress in [0, 1], a ladder
    # of that progress whatever the world's level (the curriculum's hardest at 1: 47.5-90 deg, 1.7-3 m, 2.5 cm
    # cylinders, which fit the hook's pocket), so that the rung-to-rung climb of steep ladders is practised
    # before the levels get there (at iteration 3585 the mean ladder level is 4.5 of 9: up to ~45 deg and
    # 4.3 cm rungs, no pocket holds). The open_prob share of the fresh resets of every ladder world is then
    # drawn first; of the others, prob start on staircases. Episodes on such a ladder that cannot take a rung
    # start (a sole hold beyond rung_max_theta_deg) start before it, unscored as well
    rung_progress: float | None = None
    # which way the knees of a rung start bend: "stance" (each as in the standing pose, front KFE < 0, hind > 0:
    # every run up to iteration 3585), "front_flipped" (front knees bent forward, KFE > 0, the climbing posture
    # that held under the standing PD in docs/CLIMBING_ANALYSIS.md section 4) or "flipped" (all four the other way).
    # Measured with pocket holds, held at the start's joint targets for 2 s, 8 ladders per angle (CPU, 1-3 m,
    # 2.5 cm rungs): tipped at 45 / 60 / 75 / 90 deg: stance 4, 7, 7, 8 of 8 (the front hooks' mouths face down
    # toward the ladder, so the rungs slide out as the body turns back); front_flipped 1, 0, 4, 3; flipped 0, 1,
    # 2, 3. The iteration-3585 teacher acting tips less from stance (0, 3, 4, 5) than from flipped (5, 6, 6, 8)
    # knees (docs/TRAINING_LOG.md). "mixed": each rung start draws "stance" or "flipped" with equal odds, and
    # their outcomes are logged apart as well (Metrics/*_ladder_rung_start_stance_knees and _flipped_knees), so
    # that one run compares the two instead of one run each
    rung_knees: str = "stance"
    # the rung starts' own angle curriculum (ours; Florensa et al. 2017: start where success is neither 0 nor 1):
    # each ladder world keeps a rung-start level (0-9, Terrain/mean_level_ladder_rung_start), its rung starts
    # draw the ladder's angle at that level's progress (the rest of the ladder at rung_progress, so that 2.5 cm
    # cylinders keep the pocket holds), a rung start that reaches the goal promotes it and one whose base
    # rose less than terrain.ladder_demote_below_m (or a ladder that took no rung start) demotes it. With
    # rung_progress=1 alone the rung starts were all 47.5-90 deg and none of them reached the goal in 897
    # iterations (docs/TRAINING_LOG.md, iterations 3586-4482), while the same teacher took 37% of rung starts
    # at 30 deg to the platform. The levels start at each world's ladder level (also when resuming a
    # checkpoint saved without them)
    rung_angle_curriculum: bool = False
    # which rung a rung start's hind feet take: None, uniform from rung 1 to the highest that leaves the front
    # feet a rung (starts spread over the whole climb); a number in [0, 1], that fraction of the way (0: rung 1,
    # 1: the highest). Evaluations use it (evaluate.py --rung_where) to tell climbing a long stretch of rungs
    # (from rung 1) from finishing a climb near the platform (docs/TRAINING_LOG.md, iteration 8220)
    rung_where: float | None = None
    # dismount starts (ours; docs/TRAINING_LOG.md, 2026-12-24: the failed top-outs of 52-60 deg ladders stand with
    # the base at the platform's height and the front feet under its edge): this share of the rung starts begins
    # as the teacher's top-outs land, past that edge: the front feet on the platform's top, a draw of
    # dismount_past_edge_m past its near edge, the hind feet on the highest rung a body length down the ladder from
    # its top, the base pitched as the ladder; one step back from the goal (Florensa et al. 2017). They are rung
    # starts (promote and demote the rung-start levels, Metrics/*_ladder_rung_start) and logged apart as well
    # (Metrics/*_ladder_rung_start_dismount). From them the iteration-9325 teacher reaches 23, 7, 0 of 32 goals at
    # 45, 52, 60 deg (1-3 m, pocket holds; from the highest rung 30, 18 at 45, 52). 0: none
    dismount_prob: float = 0.0
    dismount_past_edge_m: tuple[float, float] = (0.05, 0.2)  # front feet's centres past the platform's edge
    # the hind feet's rung of a dismount start counted from the top (1: the top rung); None: a body length down
    # the ladder. With the base pitched along the line from the hind feet to the platform instead of the ladder,
    # 9325 reached 7, 3 and 13 of 32 at 45 deg from the 1st, 2nd and 3rd rung from the top (docs/TRAINING_LOG.md)
    dismount_hind_rung: int | None = None
    # trap starts (ours, LadderEnv.trap_starts): this share of the fresh resets of the open ladder worlds (no
    # risers) not drawn for a rung start begins in the trap at the foot (docs/CLIMBING_ANALYSIS.md section 2):
    # standing on the floor in the default pose, the front feet's centres trap_depth_m past rung 1's near edge
    # (uniform over the depths at which the front legs and the base clear the lowest rungs and the platform by
    # trap_clearance_m; a ladder that leaves none starts before the ladder). Walking in, the teacher's front
    # feet stood 6-33 cm past that edge at 30 deg (iteration 1585, docs/TRAINING_LOG.md); the student's get there
    # 1.5 s into its approach and, handed the robot then, teacher 4682 does not get out (scripts/student_gap.py).
    # Unscored, logged apart (Metrics/*_ladder_trap_start). 0: none (README "Terrain and feet": what the
    # committed teacher makes of them)
    trap_prob: float = 0.0
    trap_depth_m: tuple[float, float] = (0.0, 0.33)
    trap_clearance_m: float = 0.01
    # the ladders of trap starts: None, the world's own (its level's); a progress in [0, 1], a ladder of that
    # progress whatever the world's level, as rung_progress does for rung starts (the trap_prob share of the
    # fresh resets of ladder worlds not drawn for a rung start is then drawn with the terrain). At least
    # ladder.risers_until_progress (trap starts need open ladders). Why: from the trap the teacher of
    # iteration 4728 reached 31 of 114 goals on 0.5-0.9 m ladders at 20-35 deg and none of 96 on 1-3 m ones
    # at 30-60 deg, while training's levels (~5.6 of 9) draw 1.2-2 m ladders (docs/TRAINING_LOG.md)
    trap_progress: float | None = None
    # bank starts (ours, #20; envs/start_bank.py): this share of the fresh resets of every ladder world starts
    # from a state of the bank file (scripts/student_gap.py --bank: where the student stood, on its evaluation
    # ladders; scripts/hang_bank.py: robots hanging still on 60-90 deg ladders; scripts/climb_bank.py: mid-climb
    # states of a policy's own successful climbs), the world taking that state's
    # ladder. Why: the student stalls 2-3 s into its climb in states that no teacher from 4682 to 8852 leaves
    # when handed the robot there (README "Status"), and no teacher yet holds on at 90 deg from its own rung
    # starts. Drawn before the other kinds of start, unscored, logged apart (Metrics/*_ladder_bank_start). 0: none
    bank_prob: float = 0.0
    bank_file: str | None = None

    def __post_init__(self):
        for name in ("prob", "open_prob", "trap_prob", "bank_prob", "dismount_prob"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"ladder_starts.{name}={getattr(self, name)}: must be a share in [0, 1]")
        lo, hi = self.trap_depth_m
        if not lo <= hi or self.trap_clearance_m < 0:
            raise ValueError(
                f"ladder_starts.trap_depth_m={self.trap_depth_m} must be a range lo <= hi (m) and "
                f"trap_clearance_m={self.trap_clearance_m} >= 0"
            )
        if self.dismount_hind_rung is not None and (
            isinstance(self.dismount_hind_rung, bool)
            or not isinstance(self.dismount_hind_rung, int)
            or self.dismount_hind_rung < 1
        ):
            raise ValueError(
                f"ladder_starts.dismount_hind_rung={self.dismount_hind_rung!r}: None or a rung counted from the "
                "top, >= 1"
            )
        lo, hi = self.dismount_past_edge_m
        if not 0.0 <= lo <= hi:
            raise ValueError(
                f"ladder_starts.dismount_past_edge_m={self.dismount_past_edge_m} must be 0 <= lo <= hi (m)"
            )
        if self.rung_hold not in RUNG_HOLDS:
            raise ValueError(f"ladder_starts.rung_hold={self.rung_hold!r}: choose one of {RUNG_HOLDS}")
        if self.rung_knees not in RUNG_KNEES:
            raise ValueError(f"ladder_starts.rung_knees={self.rung_knees!r}: choose one of {RUNG_KNEES}")
        for name in ("rung_progress", "trap_progress", "rung_where"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"ladder_starts.{name}={value!r}: must be None or a number")
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"ladder_starts.{name}={value}: must be None or in [0, 1]")
            setattr(self, name, float(value))
        if self.bank_prob > 0 and not self.bank_file:
            raise ValueError(
                f"ladder_starts.bank_prob={self.bank_prob} needs ladder_starts.bank_file (a start bank: "
                "scripts/student_gap.py, scripts/hang_bank.py or scripts/climb_bank.py --bank FILE records one)"
            )
        if self.rung_angle_curriculum and (self.rung_progress is None or self.open_prob <= 0):
            raise ValueError(
                "ladder_starts.rung_angle_curriculum=True needs rung starts on ladders of their own progress: "
                f"ladder_starts.open_prob > 0 (got {self.open_prob}) and ladder_starts.rung_progress set "
                f"(got {self.rung_progress}; e.g. 1: 2.5 cm cylinders that take pocket holds)"
            )


RUNG_HOLDS = ("sole", "pocket")
# the legs whose knees a rung start bends the other way, by ladder_starts.rung_knees (anymal_d.LEGS names)
RUNG_KNEE_FLIPS = {"stance": (), "front_flipped": ("LF", "RF"), "flipped": anymal_d.LEGS}
RUNG_KNEES = (*RUNG_KNEE_FLIPS, "mixed")  # "mixed": "stance" or "flipped", drawn per rung start


@dataclass
class LadderAssistSection:
    """A helping hand on steep ladders (ours; off by default, the paper trains without one): a constant force
    on the base toward the ladder plane and/or up, as shares of the robot's weight, on ladder worlds at least
    ``min_theta_deg`` steep while ``min_feet_up`` foot centres are ``min_foot_height_m`` or more above the floor
    and the base is short of the platform's near edge (on the ladder).

    Why: from the start at 70-90 deg no teacher has yet put a hind foot on a rung, and from rung starts there
    15-24% of the episodes tip over backwards (docs/TRAINING_LOG.md, 2026-12-24, fifth session); a pull toward
    the ladder takes the tipping moment of a body hanging off its holds, so that climbing can be met first and
    the help taken away later (lower the shares chunk by chunk to 0), after the "soft dynamics" phase of
    Zhuang et al. 2023 (parkour). The force is not observed: a policy is judged and deployed without it.

    ``min_feet_up`` 4 (the default) helps only a robot wholly on the rungs. With 1 (iterations 10358-10956) the
    pull began with the first front foot on rung 1 and pressed a robot still mounting from the floor down into
    the ladder: from the start on short 60 deg ladders the teacher trained with it reached 2 of 32 goals with the
    help and 8 without (29 and 9 timed out below rung 1; docs/TRAINING_LOG.md, 2026-12-24, sixth session).

    ``world_share`` below 1 helps only that share of the episodes (drawn per fresh episode; one resumed from an
    earlier state keeps that one's draw); the full climbs on the
    paper's ladders without it log their goals apart (``Metrics/goal_reached_ladder_steep_unhelped``), so that
    while the help is taken away training measures the climb the judge sees. Why: 12929 climbed 1-1.5 m ladders
    at 70 deg 20 of 32 times with the pull of 0.3 and once without (docs/TRAINING_LOG.md, tenth session)."""

    into_ladder_fraction: float = 0.0  # along -n, n = (-sin theta, 0, cos theta) the ladder plane's normal
    lift_fraction: float = 0.0  # along world +z
    min_theta_deg: float = 60.0  # the paper's angles (PAPER_MIN_THETA_DEG)
    min_foot_height_m: float = 0.15  # a foot centre this far above the floor: that foot is on the ladder
    min_feet_up: int = 4  # how many feet must be on the ladder (1-4)
    world_share: float = 1.0  # the share of the episodes helped, drawn per fresh episode (1: all)

    def __post_init__(self):
        for name in ("into_ladder_fraction", "lift_fraction"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"ladder_assist.{name}={value}: must be a share of the robot's weight in [0, 1]")
        if not 0.0 <= self.world_share <= 1.0:
            raise ValueError(f"ladder_assist.world_share={self.world_share}: must be a share of the episodes in [0, 1]")
        if not 0.0 <= self.min_theta_deg <= 90.0:
            raise ValueError(f"ladder_assist.min_theta_deg={self.min_theta_deg}: must be in [0, 90] (deg)")
        if self.min_foot_height_m < 0:
            raise ValueError(f"ladder_assist.min_foot_height_m={self.min_foot_height_m}: must be >= 0 (m)")
        if isinstance(self.min_feet_up, bool) or self.min_feet_up not in (1, 2, 3, 4):
            raise ValueError(f"ladder_assist.min_feet_up={self.min_feet_up}: must be 1, 2, 3 or 4 (feet)")

    @property
    def active(self) -> bool:
        return self.into_ladder_fraction > 0 or self.lift_fraction > 0

    @property
    def split(self) -> bool:
        """Whether episodes are drawn helped or not (world_share below 1 with a help that acts)."""
        return self.active and self.world_share < 1.0


# The teacher's batch layout (ours): the paper's batch of 4096 worlds x 48 steps, laid out as 8192 worlds x 24
# steps. A step's host time (the torch ops and launches of state, rewards, observations and resets) hardly
# grows with the worlds, so twice the worlds per step spread it over twice the samples (1.41x end to end on
# one H100: README, Benchmarks). `--num_envs 4096 train.num_steps_per_env=48` restores the paper's layout.
TEACHER_NUM_ENVS = 8192
TEACHER_STEPS_PER_ENV = 24


@dataclass
class LadderEnvCfg(LeggedEnvCfg):
    env: EnvSection = field(default_factory=lambda: EnvSection(num_envs=TEACHER_NUM_ENVS))
    rewards: LadderRewardsSection = field(default_factory=lambda: LadderRewardsSection(scales=LadderRewardScales()))
    # ours: three quarters ladder worlds (the paper does not give its mix); ladders lag rough walking
    terrain: TerrainSection = field(default_factory=lambda: TerrainSection(ladder_fraction=0.75))
    asset: AssetSection = field(default_factory=lambda: AssetSection(foot="hook"))
    domain_rand: LadderDomainRand = field(default_factory=LadderDomainRand)
    constraints: ConstraintsSection = field(default_factory=ConstraintsSection)
    noise: NoiseSection = field(default_factory=lambda: NoiseSection(add_noise=False))  # paper: noiseless teacher
    ladder_starts: LadderStartSection = field(default_factory=LadderStartSection)
    ladder_assist: LadderAssistSection = field(default_factory=LadderAssistSection)
    # the teacher's height scan o_e, a yaw-aligned grid around the base (paper: 2 x 1 m at 10 cm, 21 x 11 points)
    height_scan_size_m: tuple[float, float] = (2.0, 1.0)
    height_scan_resolution_m: float = 0.1
    height_scan_bvh: bool = True  # rays through a terrain BVH; False: test every geom (same heights, slower)
    # delta_f (flat terrain) is local: the height-scan points within this half size (x, y) around the base
    # (the feet of the standing robot) spread in height by less than flat_max_spread_m
    flat_footprint_half_m: tuple[float, float] = (0.45, 0.3)
    flat_max_spread_m: float = 0.04
    # and the robot stands on it: a front and a hind sole within flat_max_sole_height_m of its mean height (a
    # trot's diagonal pair passes; a robot rearing at a ladder's foot, hind feet on the floor, does not). Without
    # this a robot hanging on a steep ladder counted as on flat terrain whenever the rays under its footprint
    # passed the rungs to the floor: 88% of the steps of 90 deg rung starts, Flat Orientation then charging its
    # climbing pitch ~0.9 /s (docs/TRAINING_LOG.md, 2026-12-24, fourth session). False: the footprint alone
    flat_needs_feet: bool = True
    flat_max_sole_height_m: float = 0.05

    def __post_init__(self):
        s, lad = self.ladder_starts, self.terrain.ladder
        if s.trap_prob > 0 and s.trap_progress is not None and lad.has_risers and lad.riser_fade == "narrow":
            if s.trap_progress < lad.risers_until_progress:  # every ladder that fits boards has them: no trap
                raise ValueError(
                    f"ladder_starts.trap_progress={s.trap_progress} draws ladders with risers (terrain.ladder."
                    f"risers_until_progress={lad.risers_until_progress}, riser_fade='narrow'), where no trap start "
                    f"fits: use a trap_progress >= {lad.risers_until_progress}"
                )


# the observation groups the teacher acts and is valued on (the student distils from the same ones)
TEACHER_GROUPS = ("policy", "imu", "height_scan", "privileged")


def teacher_train_cfg(experiment: str) -> TrainCfg:
    """IPO with the IMU-encoder teacher network (paper: 15,000 epochs of 4096 worlds x 48 steps; ours: the same
    batch as 8192 x 24, see TEACHER_NUM_ENVS)."""
    cfg = TrainCfg(
        experiment_name=experiment,
        max_iterations=15000,
        num_steps_per_env=TEACHER_STEPS_PER_ENV,
        actor=TeacherModelCfg(),
        critic=TeacherModelCfg(),
        algorithm=IPOAlgorithmCfg(),
    )
    cfg.obs_groups = {"actor": list(TEACHER_GROUPS), "critic": list(TEACHER_GROUPS)}
    return cfg
