"""Exporting a trained policy for deployment: TorchScript and ONNX (one file, any batch size) plus
``policy.json``, the input layout a robot-side runtime needs (observation groups in order with their
terms, sizes and scales; action scale, default joint positions, joint order, control rates, PD gains).

    python legged_ladder/play.py --task=ladder_teacher --export      # writes <run>/exported/
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

from legged_ladder.robots import anymal_d
from legged_ladder.utils.config import to_dict
from legged_ladder.utils.registry import is_student


def policy_layout(env, train_cfg) -> dict:
    """What the exported network takes and gives: the actor's observation groups concatenated in this
    order (terms with their [start, size] inside the group), then the action convention."""
    layout = env.observation_layout()
    student = train_cfg.student if is_student(train_cfg) else None  # a student task exports its student
    groups = train_cfg.obs_groups["student" if student is not None else "actor"]
    obs = env.get_observations()
    start, entries = 0, []
    for g in groups:
        size = obs[g].shape[-1]
        entries.append(
            {
                "group": g,
                "start": start,
                "size": size,
                "terms": [{"name": n, "start": s, "size": k} for n, s, k in layout[g]],
            }
        )
        start += size
    c = env.cfg.control
    recurrent = {}
    if student is not None:
        recurrent = {
            "recurrent": {
                "rnn_type": student.rnn_type,
                "num_layers": student.rnn_num_layers,
                "hidden_size": student.rnn_hidden_dim,
                "onnx": "inputs obs, h_in [layers, batch, hidden] (and c_in for an LSTM), outputs actions, h_out "
                "(c_out): feed h_out back as the next h_in; zeros at the start of a climb",
                "torchscript": "one robot per call, the hidden state kept inside; call reset() at the start of a climb",
            }
        }
    return {
        "input": {
            "name": "obs",
            "size": start,
            "groups": entries,
            "normalization": to_dict(env.cfg.normalization),
            "note": "the network normalizes its input itself; pass observations as the env builds them",
        },
        "output": {
            "name": "actions",
            "size": env.num_actions,
            "joint_targets": "q* = default_joint_pos + action_scale * actions (rad)",
            "action_scale": c.action_scale,
            "clip_actions": env.cfg.normalization.clip_actions,
            "joint_names": list(anymal_d.JOINT_NAMES),
            "default_joint_pos_rad": [float(v) for v in anymal_d.default_joint_pos()],
        },
        "control": {
            "policy_dt_s": float(env.dt),
            "decimation": c.decimation,
            "actuator": c.actuator,
            "stiffness_nm_per_rad": c.stiffness_nm_per_rad,
            "damping_nms_per_rad": c.damping_nms_per_rad,
        },
        **recurrent,
    }


def export_policy(runner, env, train_cfg, out_dir: str | Path) -> dict[str, Path]:
    """Writes policy.pt (TorchScript), policy.onnx (weights inline, dynamic batch) and policy.json to
    ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runner.export_policy_to_jit(str(out), "policy.pt")
    model = runner.alg.get_policy().as_onnx(verbose=False).to("cpu").eval()
    size = policy_layout(env, train_cfg)["input"]["size"]
    onnx_path = out / "policy.onnx"
    for stale in (onnx_path, out / "policy.onnx.data"):
        stale.unlink(missing_ok=True)
    if getattr(model, "is_recurrent", False):  # the student: hidden state in and out, batch on its axis 1
        inputs, names_in, names_out = model.get_dummy_inputs(), model.input_names, model.output_names
        axes = {n: {1: "batch"} if n[0] in "hc" else {0: "batch"} for n in names_in + names_out}
    else:
        inputs, names_in, names_out = (torch.zeros(1, size),), ["obs"], ["actions"]
        axes = {"obs": {0: "batch"}, "actions": {0: "batch"}}
    torch.onnx.export(
        model,
        inputs,
        str(onnx_path),
        input_names=names_in,
        output_names=names_out,
        dynamic_axes=axes,
        opset_version=18,
        dynamo=False,
    )
    json_path = out / "policy.json"
    json_path.write_text(json.dumps(policy_layout(env, train_cfg), indent=2))
    return {"jit": out / "policy.pt", "onnx": onnx_path, "layout": json_path}
