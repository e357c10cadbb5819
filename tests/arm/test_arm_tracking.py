"""cobot-tracking, short: the tracker follows, gravity compensation helps, a brake on joint 3 slows the motor."""

from mract.experiments import registry


def test_tracking_and_motor_coupling(tmp_path):
    out = tmp_path / "ct"
    m = registry.get("cobot-tracking").run(None, out, duration_s=1.6, brake_start_s=0.9, governor_contacts=4)
    rms = m["tracking_rms_deg"]
    assert max(rms["j1"], rms["j2"], rms["j3"]) < 3.0
    # without the model's gravity compensation the elbow sags
    assert m["tracking_rms_without_gravity_compensation_deg"]["j3"] > 1.5 * rms["j3"]
    # the braking clutches' reaction loads the one motor: it slows, and every joint's input speed with it
    assert m["motor_speed_drop_rpm"] > 0.5
    drops = m["input_speed_drop_deg_s"]
    assert all(d > 0.05 for d in drops.values())
    assert drops["j4"] / drops["j1"] == __import__("pytest").approx(2.5 / 2.0, rel=1e-6)  # beta_4 / beta_1
    assert m["complementarity_residual_max"] <= 1e-9
    assert list(out.glob("*.png")) and list(out.glob("*.gif")) and list(out.glob("*.parquet"))

    # the governor: the path followed more slowly, every contact within its region's limit
    assert m["governor_contacts"] == 4 and m["region_limit_violations"] == 0
    assert 0.0 < m["governor_speed_ratio"] < 1.0
    assert max(m["tracking_rmse_deg"].values()) < 10.0
    assert (out / "cobot_tracking_contact_force.png").exists()
