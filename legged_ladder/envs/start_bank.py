"""Start banks: robot states recorded on ladders (with the ladder each stood on), for ladder worlds to start from.

Why (#20): the student stalls at the foot of the ladder, 2-3 s into its climb, in states its teachers do not get
out of when handed the robot there (``scripts/student_gap.py --handover_s``: teachers 4682 to 8852 alike, README
"Status"). Those states lie deeper than the trap starts (the base up to 0.37 m past rung 1's near edge), so a
teacher that is to label them well must train from them. ``scripts/student_gap.py --bank FILE`` records them; a
teacher (or student) task starts a share of its ladder episodes from them with ``ladder_starts.bank_file=FILE
ladder_starts.bank_prob=P`` (``LadderEnv``: the world takes the state's ladder, the robot the state; unscored,
logged apart as Metrics/*_ladder_bank_start).

A bank file is a ``torch.save`` dict: ``qpos`` [k, nq], ``qvel`` [k, nv], ``start_base_z`` [k] (the base height at
the recorded episode's start, which a bank start's climb is measured from: the floor for student_gap.py's banks,
the rung start for hang_bank.py's; ``meta`` may say which), ``ladders`` (the
``LadderBatch`` fields, [k] each) and ``meta`` (what recorded it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import torch

from legged_ladder.terrain.ladder import LadderBatch

FORMAT = "legged_ladder.start_bank/1"


@dataclass
class StartBank:
    qpos: torch.Tensor  # [k, nq]
    qvel: torch.Tensor  # [k, nv]
    start_base_z: torch.Tensor  # [k] m
    ladders: LadderBatch  # k rows
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return self.qpos.shape[0]

    @classmethod
    def record(cls, env, rows: torch.Tensor, **meta) -> StartBank:
        """The current states of ladder worlds ``rows`` of a ``LadderEnv`` (or its student), with their ladders."""
        rows = rows.to(env.device)
        if not bool(env.terrain.is_ladder[rows].all()):
            raise ValueError(f"StartBank.record: worlds {rows[~env.terrain.is_ladder[rows]].tolist()} hold no ladder")
        return cls(
            env.sim.qpos[rows].clone(),
            env.sim.qvel[rows].clone(),
            env.start_base_z[rows].clone(),
            env.terrain.ladder.params.take(rows),
            dict(meta),
        )

    @classmethod
    def cat(cls, banks: list[StartBank], **meta) -> StartBank:
        return cls(
            torch.cat([b.qpos for b in banks]),
            torch.cat([b.qvel for b in banks]),
            torch.cat([b.start_base_z for b in banks]),
            LadderBatch.cat([b.ladders for b in banks]),
            dict(meta),
        )

    def take(self, idx: torch.Tensor) -> StartBank:
        """The states at ``idx`` (indices or a mask), with their ladders."""
        return StartBank(self.qpos[idx], self.qvel[idx], self.start_base_z[idx], self.ladders.take(idx), self.meta)

    def to(self, device) -> StartBank:
        lad = self.ladders.map(lambda v: v.to(device))
        return StartBank(self.qpos.to(device), self.qvel.to(device), self.start_base_z.to(device), lad, self.meta)

    def save(self, path: str | Path) -> None:
        """Written whole (a temporary file renamed), so an interrupted save leaves no half bank."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        cpu = self.to("cpu")
        data = {"format": FORMAT, "qpos": cpu.qpos, "qvel": cpu.qvel, "start_base_z": cpu.start_base_z}
        tmp = path.with_name(path.name + ".tmp")
        torch.save(data | {"ladders": cpu.ladders.fields(), "meta": cpu.meta}, tmp)
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path, device, nq: int, nv: int) -> StartBank:
        """A bank for a model of ``nq`` / ``nv`` coordinates; errors name the file and what does not fit."""
        path = Path(path)
        what = f"ladder_starts.bank_file={str(path)!r}"
        if not path.is_file():
            raise FileNotFoundError(
                f"{what}: no such file (record one with scripts/student_gap.py --bank FILE, "
                "scripts/hang_bank.py --bank FILE or scripts/climb_bank.py --bank FILE)"
            )
        data = torch.load(path, map_location="cpu", weights_only=True)
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError(f"{what}: not a start bank (no format {FORMAT!r})")
        fields = set(LadderBatch.__dataclass_fields__)
        if set(data["ladders"]) != fields:
            raise ValueError(f"{what}: its ladders hold {sorted(data['ladders'])}, expected {sorted(fields)}")
        qpos, qvel = data["qpos"], data["qvel"]
        if qpos.ndim != 2 or qpos.shape[1] != nq or qvel.ndim != 2 or qvel.shape[1] != nv:
            raise ValueError(
                f"{what}: states of qpos {tuple(qpos.shape)} / qvel {tuple(qvel.shape)}, but this model has "
                f"nq={nq}, nv={nv} (recorded with another robot model?)"
            )
        k = qpos.shape[0]
        if k == 0:
            raise ValueError(f"{what}: holds no state")
        shapes = {"qvel": tuple(qvel.shape[:1]), "start_base_z": tuple(data["start_base_z"].shape)}
        shapes |= {f"ladders.{name}": tuple(t.shape) for name, t in data["ladders"].items()}
        wrong = {name: shape for name, shape in shapes.items() if shape != (k,)}
        if wrong:
            raise ValueError(f"{what}: {k} states in qpos, but shapes {wrong} (one value per state expected)")
        bank = cls(qpos, qvel, data["start_base_z"], LadderBatch(**data["ladders"]), data.get("meta", {}))
        return bank.to(device)
