# The model store: one entry per shipped model (heightnav.modelfile reads it).
# Written by `python dev/manifest.py` from the model files, git and the test
# records; tests/test_manifest.py checks it. Do not edit by hand.
astar_cnn:
  weights: astar_cnn.npz
  sha256: 3cc703af3ebd76b79822edbd9299e992cb1825a4679cab3e35761168419d929d
  network: astar_cnn
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/astar_cnn/README.md
  run: models/astar_cnn/run
  run_commit: 967bd1b
  test:
    records: models/astar_cnn/run/eval.json.gz
    episodes: 500
    success:
      train: 0.644
      less_crowded: 0.854
      more_crowded: 0.486
      less_constrained: 0.616
      more_constrained: 0.558
drl_vo:
  weights: drl_vo.npz
  sha256: fb137fc23442a62d5ee10590caa21648dd9073601bc40317913c36989b494efa
  network: drl_vo
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/drl_vo/README.md
  run: models/drl_vo/run
  run_commit: 97c9403
  test:
    records: models/drl_vo/run/eval.json.gz
    episodes: 500
    success:
      train: 0.668
      less_crowded: 0.85
      more_crowded: 0.534
      less_constrained: 0.67
      more_constrained: 0.524
dsrnn:
  weights: dsrnn.npz
  sha256: dd6e3b683144707e5b215efe503462201e2d91d31f3ee57e530146fa1dcff989
  network: dsrnn
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/dsrnn/README.md
  run: models/dsrnn/run
  run_commit: d012a1c
  test:
    records: models/dsrnn/run/eval.json.gz
    episodes: 500
    success:
      train: 0.87
      less_crowded: 0.968
      more_crowded: 0.77
      less_constrained: 0.908
      more_constrained: 0.708
height:
  weights: height.npz
  sha256: c11699ba90abecc69355e63115f15753dee4e329d8b127166369d5b9a0e9f194
  network: height
  trained_on: train
  env_steps: 29491200
  seed: 1
  weights_commit: e3316fa
  card: models/height/README.md
  run: models/height/run
  run_commit: 8724c44
  test:
    records: results/faithful/height.json
    episodes: 500
    success:
      train: 0.88
      less_crowded: 0.974
      more_crowded: 0.804
      less_constrained: 0.908
      more_constrained: 0.86
height_atrium:
  weights: height_atrium.npz
  sha256: cab32b49243ac7380594f850ec94ea3105ec61bcaa5f28484a58a15aa591bbff
  network: height
  trained_on: atrium
  env_steps: 15769600
  seed: 0
  weights_commit: e3316fa
  card: models/height_atrium/README.md
  run: models/height_atrium/run
  run_commit: 742928a
  test:
    records: results/atrium/height_atrium.json
    episodes: 500
    success:
      atrium: 0.992
height_calibrated:
  weights: height_calibrated.npz
  sha256: 4dc542de562044c2ca04e2f9047311ea86182c5ad172b8759ee44b7075fefa32
  network: height
  trained_on: train_calibrated_univ3 (a training mix)
  env_steps: 10002432
  seed: 0
  weights_commit: uncommitted
  card: models/height_calibrated/README.md
  run: models/height_calibrated/run
  run_commit: uncommitted
  test:
    records: models/height_calibrated/run/eval.json.gz
    episodes: 500
    success:
      train: 0.866
      social_force_crowd: 0.828
      fast_crowd: 0.708
      replay_eth: 0.628
      replay_hotel: 0.654
      replay_univ: 0.244
      replay_zara1: 0.638
      replay_zara2: 0.6
      train_calibrated_univ3: 0.658
height_drift:
  weights: height_drift.npz
  sha256: 53c94b14185b0973ec0d322284f7f1aec7457ae6ea2faaf668ad1524721a0fdd
  network: height
  trained_on: train (a training mix)
  env_steps: 6000640
  seed: 0
  weights_commit: cbea7e5
  card: models/height_drift/README.md
  run: models/height_drift/run
  run_commit: cbea7e5
  test:
    records: models/height_drift/run/eval.json.gz
    episodes: 500
    success:
      train: 0.878
      less_crowded: 0.984
      more_crowded: 0.754
      less_constrained: 0.904
      more_constrained: 0.86
height_hallway:
  weights: height_hallway.npz
  sha256: 7ecb2bc95d482ca6ff9980b3c601b0c11cbbe354e6a77b960e7ac79dabb31d56
  network: height
  trained_on: hallway
  env_steps: 4001792
  seed: 0
  weights_commit: e3316fa
  card: models/height_hallway/README.md
  run: models/height_hallway/run
  run_commit: c80503f
  test:
    records: results/hallway/height_hallway.json
    episodes: 200
    success:
      hallway: 0.975
height_hh:
  weights: height_hh.npz
  sha256: d3e3158f1f24e7fadf1fba337ff5f6ad242894d6301af2747d45ecc04408a219
  network: height_hh
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/height_hh/README.md
  run: models/height_hh/run
  run_commit: d0ceef3
  test:
    records: models/height_hh/run/eval.json.gz
    episodes: 500
    success:
      train: 0.868
      less_crowded: 0.964
      more_crowded: 0.728
      less_constrained: 0.872
      more_constrained: 0.822
height_no_attn:
  weights: height_no_attn.npz
  sha256: 9870615650c38b436278aa0b2ba6a8fea6119f4f716f6038eeb48bba5a919650
  network: height_no_attn
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/height_no_attn/README.md
  run: models/height_no_attn/run
  run_commit: 3f95030
  test:
    records: models/height_no_attn/run/eval.json.gz
    episodes: 500
    success:
      train: 0.828
      less_crowded: 0.944
      more_crowded: 0.706
      less_constrained: 0.876
      more_constrained: 0.768
height_paper:
  weights: height_paper.npz
  sha256: e8b1c826f95ad5ca2c067a5aa409c003c1a0f837f33e5222042ef8cd9d81715c
  network: height
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/height_paper/README.md
  run: models/height_paper/run
  run_commit: 4f78680
  test:
    records: models/height_paper/run/eval.json.gz
    episodes: 500
    success:
      train: 0.852
      less_crowded: 0.966
      more_crowded: 0.74
      less_constrained: 0.89
      more_constrained: 0.81
height_rh:
  weights: height_rh.npz
  sha256: a0e4d42df7f111f9ac46cf67906b71ce540883f302f409957e0d016fce1c30bb
  network: height_rh
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/height_rh/README.md
  run: models/height_rh/run
  run_commit: 3f5b31c
  test:
    records: models/height_rh/run/eval.json.gz
    episodes: 500
    success:
      train: 0.9
      less_crowded: 0.978
      more_crowded: 0.762
      less_constrained: 0.884
      more_constrained: 0.836
height_robust:
  weights: height_robust.npz
  sha256: 01383ed28845b094dccb9253346ae40d907ff0e77a963a1a10a8222ea4d79938
  network: height
  trained_on: mixed_crowd (a training mix)
  env_steps: 5324800
  seed: 0
  weights_commit: e3316fa
  card: models/height_robust/README.md
  run: models/height_robust/run
  run_commit: 6114d5e
  test:
    records: results/generalization/height_robust.json.gz
    episodes: 500
    success:
      train: 0.89
      social_force_crowd: 0.91
      fast_crowd: 0.75
      replay_eth: 0.66
      replay_hotel: 0.656
      replay_univ: 0.268
      replay_zara1: 0.616
      replay_zara2: 0.646
homogat:
  weights: homogat.npz
  sha256: 79fc7f94db137211d1db6b9ecb45899260358d7a69d09f2cd724d28173fd1824
  network: homogat
  trained_on: train
  env_steps: 20000768
  seed: 0
  weights_commit: e3316fa
  card: models/homogat/README.md
  run: models/homogat/run
  run_commit: 9c28e5b
  test:
    records: models/homogat/run/eval.json.gz
    episodes: 500
    success:
      train: 0.854
      less_crowded: 0.958
      more_crowded: 0.734
      less_constrained: 0.858
      more_constrained: 0.802
