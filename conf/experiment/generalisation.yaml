# @package _global_
# Held-out evaluation (issue #16): every scene family x the held-out scene seeds 10000-10007 x the
# three trackers, tracker seed 0. The held-out split is reported, never tuned on: tune on
# experiment=development (the same sweep on development seeds 0-7).
#
#   cuetrack-eval -m experiment=generalisation hydra/launcher=joblib hydra.launcher.n_jobs=2
#   cuetrack-eval -m experiment=generalisation sequence=family:walk scene_seed=10000 tracker=particle_filter   # one job
#
# A family scene is drawn from its seed (cuetrack.sim.families.draw_scene: image size, lens, rig,
# camera response, frame timing, room, lighting, person, motion), rendered once into the cache
# ($CUETRACK_CACHE); its job label is FAMILY@SEED and metrics.json has family, scene_seed, split.
hydra:
  sweeper:
    params:
      tracker: particle_filter,triangulation_kalman,triangulation_raw
      sequence: family:walk,family:occlusion,family:turn_away,family:lighting,family:distractor,family:fast,family:crouch,family:leave_return,family:lens,family:crossing
      scene_seed: range(10000,10008)
      seed: 0
