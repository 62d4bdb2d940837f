# @package _global_
# Development evaluation (issue #16): every scene family x the development scene seeds 0-7 x the
# three trackers, tracker seed 0: the split to tune and look at (figures, tests). Its held-out
# twin, experiment=generalisation (seeds 10000-10007), is only reported, never tuned on.
#
#   cuetrack-eval -m experiment=development hydra/launcher=joblib hydra.launcher.n_jobs=2
#   cuetrack-eval -m experiment=development sequence=family:walk scene_seed=0 tracker=particle_filter   # one job
#
# A family scene is drawn from its seed (cuetrack.sim.families.draw_scene: image size, lens, rig,
# camera response, frame timing, room, lighting, person, motion), rendered once into the cache
# ($CUETRACK_CACHE); its job label is FAMILY@SEED and metrics.json has family, scene_seed, split.
hydra:
  sweeper:
    params:
      tracker: particle_filter,triangulation_kalman,triangulation_raw
      sequence: family:walk,family:occlusion,family:turn_away,family:lighting,family:distractor,family:fast,family:crouch,family:leave_return,family:lens,family:crossing
      scene_seed: range(0,8)
      seed: 0
