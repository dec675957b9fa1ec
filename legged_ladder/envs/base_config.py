"""Typed configs of the legged env (legged_gym's sections) and of training (-> rsl-rl runner dict).

Defaults carry the paper's values where it gives them: 50 Hz policy over a 400 Hz PD loop, 4096 envs,
10 s episodes, termination beyond 100 degrees of base pitch or roll.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from legged_ladder.envs.mdp.costs import COST_NAMES
from legged_ladder.robots import anymal_d
from legged_ladder.terrain.generator import TerrainSection
from legged_ladder.utils.config import to_dict


@dataclass
class EnvSection:
    num_envs: int = 4096
    episode_length_s: float = 10.0
    # end an episode (as a time-out) this long after its goal was first reached; None: run the full length.
    # For distillation: a student that stands at its goal learns nothing new there (58% of the steps of
    # ladder_student's episodes came after the goal)
    end_after_goal_s: float | None = None
    seed: int = 1
    # the base yaw that the heading error, the height scan's grid and the ladder pose's yaw are taken against:
    # "twist" (the rotation's twist about world z, legged_gym's height-scan yaw) or "heading" (the body x axis's
    # ground projection, which swings and flips as that axis turns vertical: on 75-90 deg rung starts, with the base
    # inclined beyond 85 deg, it moved 104 deg in 1% of the steps, the twist 2 deg; docs/TRAINING_LOG.md, 2026-12-24,
    # fourth session). The two agree on level ground and for pure pitch or roll
    base_yaw: str = "twist"

    def __post_init__(self):
        if self.base_yaw not in ("twist", "heading"):
            raise ValueError(f"env.base_yaw={self.base_yaw!r}: use 'twist' or 'heading'")


@dataclass
class CommandsSection:
    """Goal reaching: a goal position and heading, no command time (paper, Teacher Policy Training)."""

    goal_distance_m: tuple[float, float] = (1.0, 5.0)  # from the spawn point
    # goal for the base: this high above the ground at the goal; None: the standing base height of the foot
    # in use (anymal_d.standing_base_height_m: hook 0.633 m). The paper's delta_goal is a 3D distance < 0.15 m:
    # a goal 0.1 m below the walking base (0.55 m, 510 iterations) left ~0.11 m of horizontal slack and
    # the rough policy stopped 0.14-0.2 m short of it, unscored
    goal_base_height_m: float | None = None
    goal_radius_m: float = 0.15  # delta_goal: within this distance of the goal (also "standing mode")


@dataclass
class InitStateSection:
    base_height_m: float | None = None  # spawn base height; None: the foot's standing height + spawn_clearance_m
    spawn_clearance_m: float = anymal_d.SPAWN_CLEARANCE_M  # the default pose starts this far above flat ground
    random_yaw: bool = True
    joint_pos_noise_rad: float = 0.1
    base_lin_vel_noise_m_s: float = 0.3
    base_ang_vel_noise_rad_s: float = 0.3


@dataclass
class ControlSection:
    actuator: str = "pd"  # "pd" or "net" (the actuator network, Hwangbo et al. 2019)
    actuator_net_path: str | None = None  # None: resources/actuator_nets/anymal_d_sea.pt
    stiffness_nm_per_rad: float = anymal_d.PD_STIFFNESS_NM_PER_RAD
    damping_nms_per_rad: float = anymal_d.PD_DAMPING_NMS_PER_RAD
    action_scale: float = 0.5  # q* = q_default + action_scale * action (rad)
    decimation: int = 8  # 400 Hz PD / 50 Hz policy


@dataclass
class AssetSection:
    foot: str = "ball"  # "ball" or a hook variant


@dataclass
class DomainRandSection:
    randomize_friction: bool = True
    friction_range: tuple[float, float] = (0.3, 1.2)  # foot friction coefficient, sampled per world
    randomize_base_mass: bool = True
    added_mass_range_kg: tuple[float, float] = (-3.0, 5.0)
    push_robots: bool = True
    push_interval_s: float = 5.0
    max_push_vel_m_s: float = 0.5  # added to the base's planar velocity
    external_force_base_n: float = 20.0  # constant per episode, uniform in [-f, f] per axis (world frame)
    external_torque_base_nm: float = 5.0
    external_force_feet_n: float = 5.0


@dataclass
class RewardScales:
    """Table I of the paper: each coefficient multiplies the term ``<name>`` of envs/mdp/rewards.py, then
    the policy dt."""

    position_tracking: float = 3.0
    heading_tracking: float = 0.5
    base_motion: float = 0.2
    joints: float = -0.001
    action_rate: float = -0.01
    action_smoothness: float = -0.01
    foot_slippage: float = -0.25
    flat_orientation: float = -1.0
    stand_still: float = -0.5
    stand_still_contact: float = -0.5
    collision: float = -0.1
    base_collision: float = -1.0
    termination: float = 0.0  # not in Table I; once per tip-over (x policy dt like every scale)
    stalling: float = 0.0  # not in Table I; per step of standing still away from the goal (RewardsSection)
    step_up: float = 0.0  # not in Table I; per metre of new height a standing foot reaches (rewards.py: step_up)


@dataclass
class RewardsSection:
    scales: RewardScales = field(default_factory=RewardScales)
    max_speed_m_s: float = 0.7  # v_over = max(0, |v_b| - 0.7)
    # the stalling term (ours): base slower than this, farther than that from the goal (the evaluation's stall:
    # under 5 cm in 1 s, 0.05 m/s; a climb at the paper's 0.44 m/s is well above)
    stall_speed_m_s: float = 0.1
    stall_goal_distance_m: float = 0.5
    # > 0 (ours; 1.0 in the runs from iteration 14705 on, README "Status"): the stalling term tests the base's
    # straight-line displacement over the last this many seconds (stalled: under stall_speed_m_s x this), not its
    # speed per step; 0 (the default, the runs through iteration 14704): the speed per step. Why: stalled on long
    # 60 deg ladders, teacher 14704 moved its base faster than 0.1 m/s in 91% of the steps while its base moved
    # under 5 cm per second in 54% (the evaluation's stall), so the term cost it 0.09 of its 1.0 per second
    # (docs/TRAINING_LOG.md, fourteenth session)
    stall_window_s: float = 0.0
    # the step_up term (ours): how many times a hind foot's new height counts against a front foot's (1: alike).
    # Above 1 pays the hind legs' mount, which the steep climbs lack (docs/TRAINING_LOG.md, eighth session: at 70 deg
    # the front feet step to rungs 2-3 and the hind feet stay on the floor)
    step_up_hind_weight: float = 1.0
    only_positive_rewards: bool = False

    def __post_init__(self):
        if not self.step_up_hind_weight >= 0:
            raise ValueError(f"rewards.step_up_hind_weight must be >= 0, got {self.step_up_hind_weight}")
        if not self.stall_window_s >= 0:
            raise ValueError(f"rewards.stall_window_s must be >= 0 (0: the speed per step), got {self.stall_window_s}")


@dataclass
class NormalizationSection:
    """Observation scales (multiplied before noise) and action clipping."""

    lin_vel: float = 2.0
    ang_vel: float = 0.25
    joint_pos: float = 1.0
    joint_vel: float = 0.05
    goal_distance_clip_m: float = 5.0
    imu_acc: float = 0.1  # imu_history's accelerations (m/s^2); its rates take ang_vel
    contact_force: float = 0.01  # foot_contact_force (N)
    external_force: float = 0.1  # external_wrench_base (N, Nm) and external_force_feet (N)
    ladder_rungs: float = 0.1  # the rung count in ladder_state
    height_scan_clip_m: float = 3.0  # height_scan is clipped to +-this (m)
    clip_observations: float = 100.0
    clip_actions: float = 100.0


@dataclass
class NoiseSection:
    """Uniform noise (in observation units before scaling) on the policy observations."""

    add_noise: bool = True
    noise_level: float = 1.0
    gravity: float = 0.05
    lin_vel: float = 0.1
    ang_vel: float = 0.2
    joint_pos: float = 0.01
    joint_vel: float = 1.5


@dataclass
class SimSection:
    device: str | None = None  # None: CUDA when present
    # contact pool per world (shared by the batch: nconmax x num_envs). Four hooks seated on two round rungs
    # make 32 broadphase pairs, 20 contacts, 60 constraint rows per world (sim.bench --hooks_on_rungs):
    # 48 keeps half again as much room, so that a batch of climbing worlds never overflows and resets
    nconmax: int = 48
    njmax: int = 128
    use_graph: bool = True
    broadphase: str | None = None  # None: mujoco_warp's choice; "nxn", "sap_tile", "sap_segmented" (SimConfig)
    bad_world_warn_share: float = 0.001  # warn when more world-steps than this blow up (checked every 50 steps)


@dataclass
class LeggedEnvCfg:
    env: EnvSection = field(default_factory=EnvSection)
    terrain: TerrainSection = field(default_factory=TerrainSection)
    commands: CommandsSection = field(default_factory=CommandsSection)
    init_state: InitStateSection = field(default_factory=InitStateSection)
    control: ControlSection = field(default_factory=ControlSection)
    asset: AssetSection = field(default_factory=AssetSection)
    domain_rand: DomainRandSection = field(default_factory=DomainRandSection)
    rewards: RewardsSection = field(default_factory=RewardsSection)
    normalization: NormalizationSection = field(default_factory=NormalizationSection)
    noise: NoiseSection = field(default_factory=NoiseSection)
    sim: SimSection = field(default_factory=SimSection)


# ------------------------------------------------------------------------------------------ training
@dataclass
class PolicyModelCfg:
    class_name: str = "MLPModel"
    hidden_dims: tuple[int, ...] = (512, 256, 128)
    activation: str = "elu"
    obs_normalization: bool = True
    init_std: float = 1.0


@dataclass
class AlgorithmCfg:
    class_name: str = "PPO"
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.005
    learning_rate: float = 1e-3
    max_grad_norm: float = 1.0
    schedule: str = "adaptive"
    desired_kl: float = 0.01


@dataclass
class IPOAlgorithmCfg(AlgorithmCfg):
    """rsl_rl_ext's IPO: PPO + log barriers on the env's constraint costs (extras["costs"])."""

    class_name: str = "rsl_rl_ext.algorithms:IPO"
    cost_names: tuple[str, ...] = COST_NAMES
    cost_targets: tuple[float, ...] = (0.01, 0.05, 0.5)  # per-step violation sums: rad, rad/s, Nm
    barrier_t: float = 2.0  # barrier weight 1 / (t m) on normalized cost advantages, m the relative margin
    slack_abs: float = 0.005
    slack_rel: float = 0.2


@dataclass
class TeacherModelCfg(PolicyModelCfg):
    """The paper's teacher: an MLP with its own MLP encoder for the IMU history."""

    class_name: str = "rsl_rl_ext.models:TeacherMLPModel"
    encoder_group: str = "imu"
    encoder_hidden_dims: tuple[int, ...] = (64,)
    encoder_output_dim: int = 32


@dataclass
class TrainCfg:
    experiment_name: str = "anymal_d_rough"
    run_name: str = ""
    max_iterations: int = 1500
    num_steps_per_env: int = 48  # the paper's teacher batch: 48 steps per env
    save_interval: int = 50
    seed: int = 1
    actor: PolicyModelCfg = field(default_factory=PolicyModelCfg)
    critic: PolicyModelCfg = field(default_factory=PolicyModelCfg)
    algorithm: AlgorithmCfg = field(default_factory=AlgorithmCfg)
    obs_groups: dict = field(default_factory=lambda: {"actor": ["policy"], "critic": ["policy", "privileged"]})
    logger: str | dict = "tensorboard"  # or rsl-rl's writer dict, e.g. {"class_name": "WandbLogWriter", ...}
    check_for_nan: bool = True  # rsl-rl stops on NaN observations, rewards or dones
    save_every_min: float = 5.0  # also checkpoint after this much wall time (0: only every save_interval)

    def to_rsl_rl(self) -> dict:
        """The runner dict of rsl-rl 5.5 (class names resolved by rsl-rl)."""
        cfg = to_dict(self)
        for key in ("actor", "critic"):
            model = cfg[key]
            std = model.pop("init_std")
            if key == "actor":
                model["distribution_cfg"] = {
                    "class_name": "GaussianDistribution",
                    "init_std": std,
                    "std_type": "scalar",
                }
        return cfg
