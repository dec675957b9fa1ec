"""Configs of the paper's student tasks (``ladder_student`` with the hook, ``ladder_student_ball``).

Paper, "Student Policy Training": the student sees noisy onboard proprioception o_p, a noisy IMU history
o_i^H and a noisy ladder state s_l and pose p_l (no height scan, no privileged state); a recurrent belief
encoder reconstructs the privileged state; it learns from the teacher's actions (DAgger: the student acts,
the frozen teacher labels), 4096 worlds, 120 steps per env per batch, 5,000 epochs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from legged_ladder.envs.base_config import EnvSection, PolicyModelCfg, TeacherModelCfg
from legged_ladder.envs.ladder_config import TEACHER_GROUPS, LadderEnvCfg
from legged_ladder.utils.config import to_dict


@dataclass
class StudentNoiseSection:
    """Noise on the student's observations (the paper gives no magnitudes: these are ours, in physical
    units, scaled into observation units by the env). ``*_step``: uniform per policy step (sensor noise);
    ``*_episode``: a uniform offset drawn at each episode start and held (calibration error and the
    irregular geometry of a real ladder, the paper's reason for the ladder noise)."""

    noise_level: float = 1.0  # scales every entry below (0: noiseless student observations)
    # proprioception (legged_gym's amplitudes for the terms it shares)
    projected_gravity_step: float = 0.05  # unit vector
    joint_pos_rad_step: float = 0.01  # encoder; also on the tracking error q* - q
    joint_vel_rad_s_step: float = 1.5
    goal_direction_step: float = 0.05  # unit vector: the goal comes from the base pose estimate
    goal_distance_m_step: float = 0.05
    heading_error_step: float = 0.03  # sin/cos of the heading error (about 2 deg)
    # IMU samples (400 Hz): white noise of a MEMS IMU on a walking robot, with motor vibration
    imu_acc_m_s2_step: float = 0.2
    imu_gyro_rad_s_step: float = 0.05
    # ladder state s_l (measured by hand before a climb) and pose p_l (motion capture)
    ladder_theta_deg_episode: float = 2.0
    ladder_width_m_episode: float = 0.02
    ladder_radius_m_episode: float = 0.003
    ladder_spacing_m_episode: float = 0.01
    ladder_position_m_episode: float = 0.02  # mocap marker / frame calibration
    ladder_position_m_step: float = 0.005
    ladder_yaw_deg_episode: float = 2.0
    ladder_yaw_deg_step: float = 0.5


@dataclass
class StudentLadderEnvCfg(LadderEnvCfg):
    env: EnvSection = field(default_factory=EnvSection)  # the paper's 4096 worlds (the teacher's layout is ours)
    student_noise: StudentNoiseSection = field(default_factory=StudentNoiseSection)


@dataclass
class BeliefStudentModelCfg(PolicyModelCfg):
    """The student network (rsl_rl_ext.models.student): GRU belief encoder with a gated ladder channel,
    an action MLP on proprioception and belief, a decoder of the teacher's privileged state."""

    class_name: str = "rsl_rl_ext.models:BeliefStudentModel"
    init_std: float = 0.05  # the student acts with this action noise while it learns (DAgger rollouts)
    imu_group: str = "student_imu"
    extero_group: str = "student_ladder"
    reconstruction_group: str = "privileged"
    encoder_hidden_dims: tuple[int, ...] = (64,)
    imu_encoder_dim: int = 32
    extero_encoder_dim: int = 32
    rnn_type: str = "gru"
    rnn_hidden_dim: int = 256
    rnn_num_layers: int = 1
    decoder_hidden_dims: tuple[int, ...] = (256, 128)


@dataclass
class DistillationAlgorithmCfg:
    """rsl-rl's Distillation with the belief decoder's reconstruction loss (rsl_rl_ext.algorithms)."""

    class_name: str = "rsl_rl_ext.algorithms:BeliefDistillation"
    num_learning_epochs: int = 1
    gradient_length: int = 24  # truncated BPTT: one gradient step per 24 of the batch's 120 steps
    learning_rate: float = 5e-4
    max_grad_norm: float = 1.0
    loss_type: str = "mse"
    reconstruction_coef: float = 0.5  # weight of the reconstruction loss (normalized privileged state)


STUDENT_GROUPS = ["student_policy", "student_imu", "student_ladder"]


@dataclass
class DistillationTrainCfg:
    experiment_name: str = "ladder_student"
    teacher_checkpoint: str = "resources/policies/ladder_teacher/latest.pt"  # relative to the repository
    run_name: str = ""
    max_iterations: int = 5000  # paper: 5,000 epochs
    num_steps_per_env: int = 120  # paper: 120 steps per env per batch
    save_interval: int = 50
    seed: int = 1
    student: BeliefStudentModelCfg = field(default_factory=BeliefStudentModelCfg)
    teacher: TeacherModelCfg = field(default_factory=TeacherModelCfg)
    algorithm: DistillationAlgorithmCfg = field(default_factory=DistillationAlgorithmCfg)
    obs_groups: dict = field(default_factory=lambda: {"student": list(STUDENT_GROUPS), "teacher": list(TEACHER_GROUPS)})
    logger: str | dict = "tensorboard"
    check_for_nan: bool = True
    save_every_min: float = 5.0

    def to_rsl_rl(self) -> dict:
        """The runner dict of rsl-rl 5.5: both models with a Gaussian head (the teacher's must match its
        checkpoint; the student's gives its DAgger action noise)."""
        cfg = to_dict(self)
        cfg.pop("teacher_checkpoint")
        for key in ("student", "teacher"):
            std = cfg[key].pop("init_std")
            cfg[key]["distribution_cfg"] = {"class_name": "GaussianDistribution", "init_std": std, "std_type": "scalar"}
        return cfg


def student_train_cfg(experiment: str, teacher_checkpoint: str) -> DistillationTrainCfg:
    return DistillationTrainCfg(experiment_name=experiment, teacher_checkpoint=teacher_checkpoint)
