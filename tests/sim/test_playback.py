import numpy as np

from humotion.sim.playback import simulate


def test_standing_stays_up_and_tracks(sim, standing):
    pb = simulate(sim, sim.model_qpos(standing), standing.fps)
    assert pb.fell_at_s is None and pb.fall_reason is None
    assert len(pb.times) == standing.num_frames
    assert pb.joint_error.shape == (standing.num_frames, len(sim.joint_names))
    assert pb.joint_rms().max() < 0.05
    assert pb.keypoint_rms().max() < 0.02
    assert pb.sim_s > 0 and pb.realtime_factor > 0


def test_leaning_falls_and_says_when(sim, leaning):
    pb = simulate(sim, sim.model_qpos(leaning), leaning.fps)
    assert pb.fell_at_s is not None and 0.3 < pb.fell_at_s < leaning.duration
    assert "tilted" in pb.fall_reason or "floor" in pb.fall_reason or "dropped" in pb.fall_reason
    assert len(pb.times) == int(round(pb.fell_at_s * leaning.fps)) + 1


def test_playback_can_continue_after_a_fall(sim, leaning):
    pb = simulate(sim, sim.model_qpos(leaning), leaning.fps, stop_on_fall=False)
    assert pb.fell_at_s is not None and len(pb.qpos) == leaning.num_frames
    assert np.isfinite(pb.qpos).all()
