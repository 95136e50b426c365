# Hand-written mutants for dev/mutation.py: small, realistic bugs in the simulator
# kernels, geometry, ORCA, metrics, GAE / PPO losses and the deploy rules. Each is one
# exact text replacement (it must match exactly once, else the list is stale) and names
# the tests that should catch it (run with -x: the first failure kills it).
# Why hand-written and not mutmut: the kernels are numba-compiled with cache=True, and
# numba's cache does not notice a changed callee, so every mutant needs a fresh copy of
# the tree and a cold compile (~1 min); a tool's hundreds of operator mutants per module
# would take a day on 2 cores. These are the bugs worth a test.

- id: stuck-sum
  file: src/heightnav/sim/dynamics.py
  find: "if mean / window < P.stuck_speed:"
  replace: "if mean < P.stuck_speed:"
  tests: [tests/test_env.py]
- id: stuck-window-late
  file: src/heightnav/sim/dynamics.py
  find: "check = S.step[b] >= window and"
  replace: "check = S.step[b] > window and"
  tests: [tests/test_env.py]
- id: action-digits-swapped
  file: src/heightnav/sim/actions.py
  find: "return action // 3 - 1, action % 3 - 1"
  replace: "return action % 3 - 1, action // 3 - 1"
  tests: [tests/test_actions.py, tests/test_fidelity.py]
- id: action-clip-lower
  file: src/heightnav/sim/actions.py
  find: "min(max_rotation, max(-max_rotation, w + dw * delta_rotation))"
  replace: "min(max_rotation, w + dw * delta_rotation)"
  tests: [tests/test_actions.py, tests/test_fidelity.py]
- id: nearest-action-normalization
  file: src/heightnav/sim/actions.py
  find: "((nw - w_des[b]) / max_rotation) ** 2"
  replace: "((nw - w_des[b]) / max_speed) ** 2"
  tests: [tests/test_actions.py, tests/test_planners.py]
  # equivalent: the candidates form a product grid {v-, v, v+} x {w-, w, w+} and the
  # cost is a sum of a v term and a w term, so the argmin is the nearest v level with
  # the nearest w level whatever the weights (up to exact ties, which go low either way)
  equivalent: true
- id: wheel-half-track
  file: src/heightnav/sim/dynamics.py
  find: "half = 0.5 * track_width"
  replace: "half = track_width"
  tests: [tests/test_fidelity.py]
- id: wheel-noise-track
  file: src/heightnav/sim/dynamics.py
  find: "w = w + (right_noise - left_noise) / P.track_width"
  replace: "w = w + (right_noise - left_noise) * P.track_width"
  tests: [tests/test_fidelity.py]
- id: start-delay-off-by-one
  file: src/heightnav/sim/dynamics.py
  find: "if S.step[b] < P.start_delay:"
  replace: "if S.step[b] <= P.start_delay:"
  tests: [tests/test_fidelity.py]
- id: arc-sign
  file: src/heightnav/sim/dynamics.py
  find: "dy = -v_eff / w_eff * (math.cos(th1) - math.cos(th))"
  replace: "dy = v_eff / w_eff * (math.cos(th1) - math.cos(th))"
  tests: [tests/test_fidelity.py]
- id: bicycle-no-lower-clip
  file: src/heightnav/sim/dynamics.py
  find: "steer = min(P.max_steering, max(-P.max_steering, steer))"
  replace: "steer = min(P.max_steering, steer)"
  tests: [tests/test_fidelity.py]
- id: collision-strict
  file: src/heightnav/sim/dynamics.py
  find: "elif d_human <= 0.0 or d_obst <= 0.0 or d_wall <= 0.0:"
  replace: "elif d_human < -0.05 or d_obst <= 0.0 or d_wall <= 0.0:"
  tests: [tests/test_env.py, tests/test_metrics.py]
- id: discomfort-sign
  file: src/heightnav/sim/dynamics.py
  find: "terms[R_DISCOMFORT] = d_min - P.discomfort_dist"
  replace: "terms[R_DISCOMFORT] = P.discomfort_dist - d_min"
  tests: [tests/test_env.py, tests/test_fidelity.py]
- id: timeout-one-late
  file: src/heightnav/sim/dynamics.py
  find: "if outcome == RUNNING and S.step[b] >= P.max_steps:"
  replace: "if outcome == RUNNING and S.step[b] > P.max_steps:"
  tests: [tests/test_env.py]
- id: fov-not-wrapped
  file: src/heightnav/sim/sensors.py
  find: "rel = math.atan2(math.sin(rel), math.cos(rel))\n    return abs(rel) <= P.detect_half_fov"
  replace: "return abs(rel) <= P.detect_half_fov"
  tests: [tests/test_env.py]
- id: occlusion-radius-zero
  file: src/heightnav/sim/sensors.py
  find: "S.n_verts[b], S.pos[b], hr, S.active[b], H, P.ray_range)"
  replace: "S.n_verts[b], S.pos[b], 0.0, S.active[b], H, P.ray_range)"
  tests: [tests/test_env.py]
- id: range-max-slack
  file: src/heightnav/sim/sensors.py
  find: "if d < P.detect_min or d > P.detect_max:"
  replace: "if d < P.detect_min or d > P.detect_max + 0.5:"
  tests: [tests/test_env.py]
- id: sort-farthest-first
  file: src/heightnav/sim/sensors.py
  find: "while k > 0 and d < order_d[k - 1]:"
  replace: "while k > 0 and d > order_d[k - 1]:"
  tests: [tests/test_env.py]
- id: human-velocity-axis
  file: src/heightnav/sim/sensors.py
  find: "humans[b, k, 2] = S.vel[b, i, 0]"
  replace: "humans[b, k, 2] = S.vel[b, i, 1]"
  tests: [tests/test_env.py, tests/test_observer.py]
- id: obstacle-gap-one-radius
  file: src/heightnav/sim/placement.py
  find: "if dist - ra - rb >= gap:"
  replace: "if dist - ra >= gap:"
  tests: [tests/test_env.py]
- id: human-clear-of-robot
  file: src/heightnav/sim/placement.py
  find: "clearance = max(near, start_clearance) if k == 0 else near"
  replace: "clearance = near"
  tests: [tests/test_fidelity.py, tests/test_env.py]
- id: orca-agent-horizon
  file: src/heightnav/sim/orca.py
  find: "inv_th = 1.0 / time_horizon\n"
  replace: "inv_th = 1.0 / time_horizon_obst\n"
  tests: [tests/test_orca.py]
- id: ray-circle-far-root
  file: src/heightnav/sim/geometry.py
  find: "return b - math.sqrt(disc)"
  replace: "return b + math.sqrt(disc)"
  tests: [tests/test_env.py, tests/test_geometry.py]
- id: rect-distance-inside
  file: src/heightnav/sim/geometry.py
  find: "return math.sqrt(ox * ox + oy * oy) + min(max(lx, ly), 0.0)"
  replace: "return math.sqrt(ox * ox + oy * oy)"
  tests: [tests/test_geometry.py, tests/test_env.py]
- id: wall-distance-one-axis
  file: src/heightnav/sim/geometry.py
  find: "return min(half - abs(px), half - abs(py))"
  replace: "return half - abs(px)"
  tests: [tests/test_geometry.py, tests/test_env.py]
- id: gae-no-done-mask
  file: src/heightnav/rl/storage.py
  find: "delta = rewards[t] + gamma * next_value * not_done[t] - values[t]"
  replace: "delta = rewards[t] + gamma * next_value - values[t]"
  tests: [tests/test_rl.py]
- id: gae-no-lambda
  file: src/heightnav/rl/storage.py
  find: "last = delta + gamma * gae_lambda * not_done[t] * last"
  replace: "last = delta + gamma * not_done[t] * last"
  tests: [tests/test_rl.py]
- id: ppo-min-instead-of-max
  file: src/heightnav/rl/ppo.py
  find: "return torch.max(unclipped, clipped).mean()"
  replace: "return torch.min(unclipped, clipped).mean()"
  tests: [tests/test_rl.py]
- id: ppo-clip-band-one-sided
  file: src/heightnav/rl/ppo.py
  find: "clipped = -advantages * ratio.clamp(1 - clip_coef, 1 + clip_coef)"
  replace: "clipped = -advantages * ratio.clamp(max=1 + clip_coef)"
  tests: [tests/test_rl.py]
- id: value-clip-absolute
  file: src/heightnav/rl/ppo.py
  find: "clipped = old_values + (values - old_values).clamp(-clip_coef, clip_coef)"
  replace: "clipped = values.clamp(-clip_coef, clip_coef)"
  tests: [tests/test_rl.py]
- id: metrics-collision-set
  file: src/heightnav/core/metrics.py
  find: '"collision_rate": ("collision_human", "collision_obstacle", "collision_wall"),'
  replace: '"collision_rate": ("collision_human", "collision_obstacle"),'
  tests: [tests/test_metrics.py, tests/test_eval.py]
- id: wilson-z-squared
  file: src/heightnav/core/metrics.py
  find: "denom = 1.0 + z * z / n"
  replace: "denom = 1.0 + z / n"
  tests: [tests/test_metrics.py]
- id: spl-no-max
  file: src/heightnav/core/metrics.py
  find: "return shortest / max(driven, shortest, 1e-9)"
  replace: "return shortest / max(driven, 1e-9)"
  tests: [tests/test_metrics.py]
- id: sem-population
  file: src/heightnav/core/metrics.py
  find: "var = sum((v - mean) ** 2 for v in values) / (n - 1)"
  replace: "var = sum((v - mean) ** 2 for v in values) / n"
  tests: [tests/test_metrics.py]
- id: integrator-deltas-swapped
  file: src/heightnav/deploy/controller.py
  find: "apply_action(self.v, self.w, int(action), self.dv, self.dw,"
  replace: "apply_action(self.v, self.w, int(action), self.dw, self.dv,"
  tests: [tests/test_deploy.py, tests/test_ros.py]
- id: integrator-limits-swapped
  file: src/heightnav/deploy/controller.py
  find: "                                      self.v_max, self.w_max, self.forward_only)"
  replace: "                                      self.w_max, self.v_max, self.forward_only)"
  tests: [tests/test_deploy.py, tests/test_ros.py]
- id: ros-odom-stale-ignored
  file: src/heightnav/deploy/ros_node.py
  find: "if self.odom is None or now - self.odom[3] > self.stale_s:"
  replace: "if self.odom is None:"
  tests: [tests/test_ros.py, tests/test_ros_faults.py]
- id: ros-future-stamp-accepted
  file: src/heightnav/deploy/ros_node.py
  find: "if stamp - clock > self.stale_s:"
  replace: "if stamp - clock > 1e9:"
  tests: [tests/test_ros.py, tests/test_ros_faults.py]
- id: human-cap-marks-all-detected
  file: src/heightnav/sim/sensors.py
  find: "for k in range(min(n_seen, m)):"
  replace: "for k in range(n_seen):"
  tests: [tests/test_mixture.py]
- id: mixture-episode-env-not-offset
  file: src/heightnav/sim/mixture.py
  find: "\"env\": int(rec[\"env\"]) + int(self.offsets[k]),"
  replace: "\"env\": int(rec[\"env\"]),"
  tests: [tests/test_mixture.py]
- id: mixture-final-obs-of-next-episode
  file: src/heightnav/sim/mixture.py
  find: "i.get(\"final_obs\", r[0])"
  replace: "r[0]"
  tests: [tests/test_mixture.py]
# round 3: seeds, seed-level statistics, placement fallbacks, zero humans, sweeps
- id: seed-range-upper-unchecked
  file: src/heightnav/sim/env.py
  find: "if low < 0 or high >= SEED_LIMIT:"
  replace: "if low < 0:"
  tests: [tests/test_env.py::test_seeds_outside_the_int64_range_are_refused_not_wrapped]
- id: cli-negative-seed-accepted
  file: src/heightnav/argtypes.py
  find: "seed = integer(0, SEED_LIMIT - 1,"
  replace: "seed = integer(None, SEED_LIMIT - 1,"
  tests: [tests/test_cli.py::test_bad_arguments_are_refused_before_any_work]
- id: t-interval-df-n
  file: src/heightnav/eval/stats.py
  find: "half = float(stats.t.ppf(0.5 + level / 2, x.size - 1)) * sd / math.sqrt(x.size)"
  replace: "half = float(stats.t.ppf(0.5 + level / 2, x.size)) * sd / math.sqrt(x.size)"
  tests: [tests/test_stats.py]
- id: welch-df-pooled
  file: src/heightnav/eval/stats.py
  find: "df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))"
  replace: "df = float(x.size + y.size - 2)"
  tests: [tests/test_stats.py]
- id: holm-is-bonferroni
  file: src/heightnav/eval/stats.py
  find: "running = max(running, min(1.0, (len(order) - rank) * p_values[i]))"
  replace: "running = min(1.0, len(order) * p_values[i])"
  tests: [tests/test_stats.py]
- id: fallback-limit-never-refuses
  file: src/heightnav/eval/evaluate.py
  find: "if severe > FALLBACK_LIMIT * len(seeds) and not allow:"
  replace: "if severe > len(seeds) and not allow:"
  tests: [tests/test_faults.py::test_eval_refuses_a_scenario_whose_episodes_fall_back_unless_asked]
- id: goal-seeker-empty-crowd
  file: src/heightnav/policies/simple.py
  find: "np.where(blocking, h_dist, np.inf).min(axis=1, initial=np.inf)"
  replace: "np.where(blocking, h_dist, np.inf).min(axis=1)"
  tests: [tests/test_cli.py::test_a_world_without_humans_runs_everywhere]
- id: nan-weights-loaded
  file: src/heightnav/policies/spec.py
  find: "if v.is_floating_point() and not bool(v.isfinite().all())]"
  replace: "if v.is_floating_point() and False]"
  tests: [tests/test_rl.py::test_bad_checkpoints_give_clear_errors]
- id: sweep-trial-tested-only-at-the-end
  file: src/heightnav/sweep.py
  find: "if spec.get(\"eval\") and not stop:"
  replace: "if False:"
  tests: [tests/test_sweep.py::test_a_trial_that_keeps_crashing_is_marked_failed_and_the_others_finish]
- id: orca-neighbour-range-not-shrunk
  file: src/heightnav/sim/orca.py
  find: "range_sq = nb_dist[n_nb - 1]"
  replace: "range_sq = range_sq"
  tests: [tests/test_orca.py::test_only_the_k_nearest_neighbours_constrain_an_agent_in_a_dense_crowd]
- id: stale-obstacle-circles
  file: src/heightnav/sim/sensors.py
  find: "    while c < cap and out_mask[c]:\n        out[c, 0] = 0.0\n        out[c, 1] = 0.0\n        out_mask[c] = False\n        c += 1"
  replace: "    while c < cap and out_mask[c]:\n        out[c, 0] = 0.0\n        out[c, 1] = 0.0\n        c += 1"
  tests: [tests/test_env.py::test_obstacle_circles_of_a_previous_world_never_linger]
- id: humans-spawn-one-radius-apart
  file: src/heightnav/sim/placement.py
  find: "(S.pos[b, j, 1] - y) ** 2 < (2 * hr + _CLEAR) ** 2:"
  replace: "(S.pos[b, j, 1] - y) ** 2 < (hr + _CLEAR) ** 2:"
  tests: [tests/test_env.py::test_humans_are_spawned_apart_by_two_radii_and_the_clearance]
- id: detection-range-min-ignored
  file: src/heightnav/sim/sensors.py
  find: "if d < P.detect_min or d > P.detect_max:"
  replace: "if d > P.detect_max:"
  tests: [tests/test_env.py::test_observation_matches_an_independent_numpy_computation]
- id: free-goal-upper-half-only
  file: src/heightnav/sim/placement.py
  find: "dist = uniform_range(rng, b, P.goal_dist_min, P.goal_dist_max)\n            ang = uniform_range(rng, b, -math.pi, math.pi)"
  replace: "dist = uniform_range(rng, b, P.goal_dist_min, P.goal_dist_max)\n            ang = uniform_range(rng, b, 0.0, math.pi)"
  tests: [tests/test_env.py::test_without_a_start_goal_box_the_goal_is_any_direction_at_the_set_distance]
- id: numpy-runtime-softmax-over-padding
  file: src/heightnav/policies/numpy_nets.py
  find: "return e / e.sum(-1, keepdims=True) * mask"
  replace: "return e / e.sum(-1, keepdims=True)"
  tests: [tests/test_numpy_runtime.py::test_numpy_masked_softmax_equals_torch_s_including_rows_with_nothing_visible]
- id: numpy-dsrnn-padding-keeps-state
  file: src/heightnav/policies/numpy_nets.py
  find: "        spatial_h = spatial_h * mask[..., None]  # padding keeps no state"
  replace: "        spatial_h = spatial_h  # padding keeps no state"
  tests: [tests/test_numpy_runtime.py::test_numpy_runtime_equals_the_torch_network_on_recorded_observations]
- id: map-blobs-four-of-eight-neighbours
  file: src/heightnav/maps/io.py
  find: "for dr, dc in ((0, -1), (-1, -1), (-1, 0), (-1, 1)):"
  replace: "for dr, dc in ((0, -1), (-1, 0)):"
  tests: [tests/test_maps.py::test_clean_occupancy_equals_a_flood_fill_on_random_grids]
- id: auto-runtime-needs-torch
  file: src/heightnav/policies/spec.py
  find: "if runtime == \"numpy\" or (runtime == \"auto\" and not has_torch()):"
  replace: "if runtime == \"numpy\":"
  tests: [tests/test_light_install.py::test_the_commands_run_without_torch_and_training_says_what_to_install]
- id: runner-records-filler-episodes
  file: src/heightnav/core/runner.py
  find: "if rec[\"seed\"] in wanted and rec[\"seed\"] not in records:"
  replace: "if rec[\"seed\"] not in records:"
  tests: [tests/test_eval.py::test_runner_records_each_wanted_seed_and_no_filler_episode]
- id: periodic-checkpoints-skipped
  file: src/heightnav/rl/callbacks.py
  find: "if trainer.update % trainer.cfg.checkpoint_every == 0:"
  replace: "if False:"
  tests: [tests/test_eval.py::test_checkpoint_selection_and_failure_rendering]
- id: resume-ignores-the-reward-normalizer
  file: src/heightnav/rl/trainer.py
  find: "std.mean, std.var, std.count = ckpt[\"reward_norm\"]"
  replace: "std.mean = std.mean"
  tests: [tests/test_rl.py::test_a_checkpoint_written_before_the_ppo_split_resumes]
- id: world-ignores-the-human-cap
  file: src/heightnav/sim/world.py
  find: "max_humans=cfg.sensors.max_humans or capacity,"
  replace: "max_humans=capacity,"
  tests: [tests/test_mixture.py::test_a_capped_human_set_holds_the_nearest_detected_humans]
- id: world-drops-the-overrides-of-a-world
  file: src/heightnav/sim/world.py
  find: "        if not overrides:\n            return scenario\n"
  replace: "        return scenario\n"
  tests: [tests/test_world.py]
- id: store-lists-every-file
  file: src/heightnav/modelfile.py
  find: "    return sorted(_manifest())"
  replace: "    return sorted(p.stem for p in SHIPPED_DIR.glob(f\"*{SUFFIX}\"))"
  tests: [tests/test_manifest.py]
- id: contact-speed-sign-flipped
  file: src/heightnav/sim/dynamics.py
  find: "return vx * ux + vy * uy, -(hvx * ux + hvy * uy)"
  replace: "return -(vx * ux + vy * uy), hvx * ux + hvy * uy"
  tests: [tests/test_metrics.py]
- id: at-fault-without-the-creep-margin
  file: src/heightnav/core/metrics.py
  find: "return float(record[\"contact_robot_speed\"]) > AT_FAULT_SPEED"
  replace: "return float(record[\"contact_robot_speed\"]) > 0.0"
  tests: [tests/test_metrics.py]
- id: fused-believes-every-scan-return
  file: src/heightnav/sim/sensors.py
  find: "    if scan_range < ray_range and scan_range < map_range - tolerance:"
  replace: "    if scan_range < ray_range:"
  tests: [tests/test_drift.py]
- id: lidar-keeps-the-detected-people
  file: src/heightnav/sim/sensors.py
  find: "        if hit[k] >= 0 and detected[b, hit[k]]:"
  replace: "        if False:"
  tests: [tests/test_drift.py]
- id: moved-obstacle-ignores-the-placed-ones
  file: src/heightnav/sim/placement.py
  find: "            for j in range(out):\n                if not _rects_separated(S.rects[b, j], cand, _CLEAR):"
  replace: "            for j in range(0):\n                if not _rects_separated(S.rects[b, j], cand, _CLEAR):"
  tests: [tests/test_drift.py]
- id: moved-obstacle-may-cover-the-start
  file: src/heightnav/sim/placement.py
  find: "                continue\n            # clear of the world's final rectangles so far"
  replace: "                pass\n            # clear of the world's final rectangles so far"
  tests: [tests/test_drift.py]
- id: obstacle-vertices-of-the-world
  file: src/heightnav/sim/sensors.py
  find: "            x, y = rect_corner(S.map_rects[b, k], m)"
  replace: "            x, y = rect_corner(S.rects[b, k], m)"
  tests: [tests/test_drift.py]
- id: astar-plans-on-the-world
  file: src/heightnav/policies/astar.py
  find: "res = self.grid.plan(s.map_rects[b], int(s.n_map_rects[b]), tuple(robot),"
  replace: "res = self.grid.plan(s.rects[b], int(s.n_rects[b]), tuple(robot),"
  tests: [tests/test_drift.py]
- id: drift-moves-the-map-too
  file: src/heightnav/sim/placement.py
  find: "            S.map_rects[b, :S.n_rects[b]] = S.rects[b, :S.n_rects[b]]\n"
  replace: ""
  tests: [tests/test_drift.py]
- id: scan-cloud-keeps-the-detected-people
  file: src/heightnav/deploy/scan_filter.py
  find: "            valid &= near > self.person_reach"
  replace: "            valid &= near > -1.0"
  tests: [tests/test_scan_filter.py]
- id: node-drives-on-a-stale-scan
  file: src/heightnav/deploy/ros_node.py
  find: "            if self.scan_arrival is None or now - self.scan_arrival > self.stale_s:"
  replace: "            if self.scan_arrival is None:"
  tests: [tests/test_ros.py]
- id: viewer-hides-the-map
  file: src/heightnav/viz/viewer.html
  find: "      for (const o of w.map_obstacles) { poly(o); ctx.stroke(); }\n"
  replace: ""
  tests: [tests/test_viewer.py]
- id: dsrnn-authors-form-still-masks
  file: src/heightnav/policies/baselines.py
  find: "        weights = masked_softmax(scores, mask if self.pad_fill is None\n                                 else torch.ones_like(mask))"
  replace: "        weights = masked_softmax(scores, mask)"
  tests: [tests/test_policies.py]
- id: crowd-fit-ignores-the-replayed-people
  file: src/heightnav/eval/crowd_fit.py
  find: "        active[:, others] = rep(win.present[:, k], quantiles, 0)"
  replace: "        active[:, others] = False"
  tests: [tests/test_crowd_fit.py]
- id: crowd-speeds-count-the-standing
  file: src/heightnav/eval/crowd_fit.py
  find: "    moving = speed[speed >= MOVING_SPEED]"
  replace: "    moving = speed"
  tests: [tests/test_crowd_fit.py]
- id: calibrated-margin-adds-the-body
  file: src/heightnav/eval/crowd_fit.py
  find: "safety_margin=round(params[\"planning_radius\"] - BODY_RADIUS, 3)"
  replace: "safety_margin=round(params[\"planning_radius\"], 3)"
  tests: [tests/test_crowd_fit.py]
- id: negative-margin-without-a-floor
  file: src/heightnav/config.py
  find: "and min(h.radius, r.radius * h.robot_radius_scale) + h.safety_margin > 0"
  replace: "and min(h.radius, r.radius * h.robot_radius_scale) + h.safety_margin > -1"
  tests: [tests/test_crowd_fit.py]
- id: crowd-window-goal-is-the-start
  file: src/heightnav/eval/crowd_fit.py
  find: "        out.goal[i] = t.positions[-1]"
  replace: "        out.goal[i] = t.positions[0]"
  tests: [tests/test_crowd_fit.py]
- id: joint-simulation-replays-everybody
  file: src/heightnav/eval/crowd_fit.py
  find: "        replayed = ~simulated[:, others] | (k == 0)"
  replace: "        replayed = ~simulated[:, others] | True"
  tests: [tests/test_crowd_fit.py]
- id: height-authors-temperature-ignored
  file: src/heightnav/policies/height.py
  find: "            scale = attention_score_scale(self.rh_temperature, h.shape[1], self.rh_size)"
  replace: "            scale = attention_score_scale(\"sqrt\", h.shape[1], self.rh_size)"
  tests: [tests/test_policies.py]
- id: numpy-height-drops-the-authors-pre-projection
  file: src/heightnav/policies/numpy_height.py
  find: "                qkv = [(pw @ qw, pb @ qw + qb) for (pw, pb), (qw, qb) in"
  replace: "                qkv = [(qw, qb) for (pw, pb), (qw, qb) in"
  tests: [tests/test_numpy_runtime.py]
- id: waypoint-reward-paid-again
  file: src/heightnav/policies/astar.py
  find: "        new = arrived & ~self._visited"
  replace: "        new = arrived"
  tests: [tests/test_planners.py]
- id: forward-only-still-reverses
  file: src/heightnav/sim/actions.py
  find: "    lowest = 0.0 if forward_only else -max_speed"
  replace: "    lowest = -max_speed"
  tests: [tests/test_drl_vo_faithful.py]
- id: grid-velocity-not-rotated
  file: src/heightnav/sim/sensors.py
  find: "                        out[2 * g + r, col] = -s * humans[k, 2] + c * humans[k, 3]"
  replace: "                        out[2 * g + r, col] = humans[k, 3]"
  tests: [tests/test_drl_vo_faithful.py]
- id: vo-cone-not-wrapped
  file: src/heightnav/policies/vo_heading.py
  find: "    into = np.abs(_wrap(np.arctan2(ry, rx) - bearing[:, None, :])) <= half_angle[:, None, :]"
  replace: "    into = np.abs(np.arctan2(ry, rx) - bearing[:, None, :]) <= half_angle[:, None, :]"
  tests: [tests/test_drl_vo_faithful.py]
- id: vo-heading-ignores-the-robot-speed
  file: src/heightnav/policies/vo_heading.py
  find: "    rx = speed[:, None, None] * np.cos(theta)[None, :, None] - vel[:, None, :, 0]"
  replace: "    rx = 0.5 * np.cos(theta)[None, :, None] - vel[:, None, :, 0]"
  tests: [tests/test_drl_vo_faithful.py]
- id: trained-network-forgets-its-robot
  file: src/heightnav/policies/spec.py
  find: "KEPT_DESIGN = ((\"sensors\", \"grid_velocity\"), (\"robot\", \"reverse\"))"
  replace: "KEPT_DESIGN = ((\"sensors\", \"grid_velocity\"),)"
  tests: [tests/test_drl_vo_faithful.py]
- id: replay-bound-without-slack
  file: src/heightnav/eval/replay_bound.py
  find: "    slack = cell * math.sqrt(0.5)  # a cell's half diagonal: the optimistic margin"
  replace: "    slack = 0.0"
  tests: [tests/test_replay_bound.py]
- id: replay-bound-ignores-the-start-delay
  file: src/heightnav/eval/replay_bound.py
  find: "        if k > frozen_steps:"
  replace: "        if True:"
  tests: [tests/test_replay_bound.py]
- id: ros-node-acts-twice-on-one-instant
  file: src/heightnav/deploy/ros_node.py
  find: "        if stamp <= self.acted_stamp:"
  replace: "        if False:"
  tests: [tests/test_ros.py]
- id: milestone-checkpoints-not-kept
  file: src/heightnav/rl/trainer.py
  find: "            if not (every and int(old.stem.split(\"_\")[1]) % every == 0):"
  replace: "            if True:"
  tests: [tests/test_rl.py]
- id: weight-average-without-its-ramp
  file: src/heightnav/rl/average.py
  find: "    return min(decay, (1.0 + updates_done) / (10.0 + updates_done))"
  replace: "    return decay"
  tests: [tests/test_weight_average.py]
- id: checkpoint-stores-the-last-weights-as-the-policy
  file: src/heightnav/rl/trainer.py
  find: "            \"model\": {k: v.cpu() for k, v in self.policy_net.state_dict().items()},"
  replace: "            \"model\": {k: v.cpu() for k, v in self.net.state_dict().items()},"
  tests: [tests/test_weight_average.py]
- id: resume-trains-the-average
  file: src/heightnav/rl/trainer.py
  find: "        self.net.load_state_dict(ckpt.get(\"train_model\", ckpt[\"model\"]))"
  replace: "        self.net.load_state_dict(ckpt[\"model\"])"
  tests: [tests/test_weight_average.py]
- id: sweep-ignores-its-init-weights
  file: src/heightnav/sweep.py
  find: "        cmd += [\"--init\", str(trial.init)]"
  replace: "        pass"
  tests: [tests/test_sweep.py::test_trials_start_from_the_specs_init_weights_kept_with_the_sweep]
