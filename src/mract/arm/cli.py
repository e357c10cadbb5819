"""`mract safe-speed`: the largest motor speed whose worst-case contact stays within a body region's limits."""

from __future__ import annotations

import json
from typing import Optional

import typer


def _numbers(option: str, text: str, n: int):
    from mract.errors import InputError

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(option, text, f"{n} comma-separated numbers") from None
    if len(values) != n:
        raise InputError(option, text, f"{n} comma-separated numbers")
    return values


def safe_speed_command(
    config: str = typer.Argument(..., help="arm config TOML or reference name (cobot-5dof)"),
    region: str = typer.Option(..., "--region", help="ISO/TS 15066 body region of the config's \\[contact.regions]"),
    current: Optional[float] = typer.Option(None, "--current", help="clutch current cap, A (default: the coil limit)"),
    pose: Optional[str] = typer.Option(None, "--pose", help="check this pose only (comma-separated joint angles, rad; "
                                       "default: the collaborative workspace, 400 seeded poses)"),
    normal: Optional[str] = typer.Option(None, "--normal", help="contact normal x,y,z (default: 64 directions)"),
    clamped: bool = typer.Option(False, "--clamped", help="the body region cannot recoil: quasi-static limits only"),
    as_json: bool = typer.Option(False, "--json", help='print {"motor_speed_rpm": ..., ...} only'),
):
    """Motor speed (rpm) at which the worst contact with REGION (the arm's kinetic energy plus its capped
    clutches pushing through the contact, and the quasi-static clamp) stays within ISO/TS 15066 at every pose
    and normal checked. 0 when no speed is safe (the reason is printed)."""
    import numpy as np

    from mract.arm.model import ArmModel, load_arm
    from mract.arm.safety import collaborative_poses, region_check
    from mract.errors import InputError

    model = ArmModel(load_arm(config))
    poses = collaborative_poses(model) if pose is None else np.array([_numbers("--pose", pose, model.n)])
    normals = None
    if normal is not None:
        normals = np.array([_numbers("--normal", normal, 3)])
        if not np.linalg.norm(normals) > 0:
            raise InputError("--normal", normal, "a non-zero vector")
    r = region_check(model, region, poses, normals, current, clamped=clamped)
    if as_json:
        print(json.dumps(r))
        return
    reg = model.cfg.regions[region]
    print(f"{model.cfg.name}, region {region}{' (clamped)' if clamped else ''}: m_H {reg.effective_mass_kg:g} kg, "
          f"k {reg.spring_N_per_mm:g} N/mm, limits: transient {r['transient_limit_N']:.4g} N, quasi-static "
          f"{r['quasi_static_limit_N']:.4g} N; clutch current cap {r['current_a']:g} A; {r['poses']} poses x "
          f"{r['normals']} normals")
    print(f"binding: {r['binding_reason']} at pose {np.round(r['binding_pose'], 3).tolist()}, normal "
          f"{np.round(r['binding_normal'], 3).tolist()}" + ("" if r["feasible"] else " -> no safe speed"))
    print(f"{r['motor_speed_rpm']:.6g}")


def register(app: typer.Typer) -> None:
    app.command("safe-speed")(safe_speed_command)
