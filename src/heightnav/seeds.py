"""The seed scheme: which episode seeds training, validation and tests draw from.

Every episode is a pure function of (scenario, seed); these ranges keep the three uses
apart, so test numbers never come from an episode a run trained or was selected on.
"""

# Episode seeds are disjoint by construction: a training run with seed s draws its
# episodes from [s * TRAIN_SEED_STRIDE, (s + 1) * TRAIN_SEED_STRIDE) (s < 1000), the
# evaluation during training from VALIDATION_SEED_BASE + k, and tests (heightnav eval)
# from TEST_SEED_BASE + offset + k.
SEED_LIMIT = 2**63
"""Episode seeds lie in [0, 2**63): int64, and env b of a batch gets seed + b, so the
last env's seed must lie there too (never wrapped into another env's episode)."""
TRAIN_SEED_STRIDE = 1_000_000_000
VALIDATION_SEED_BASE = 1_000_000_000_000
TEST_SEED_BASE = 2_000_000_000_000
# A data-parallel run (TrainConfig.workers) splits its seed range into MAX_WORKERS blocks:
# worker w draws from seed * TRAIN_SEED_STRIDE + w * WORKER_SEED_STRIDE on (worker 0 is
# the single-process run's stream: one worker trains exactly as before).
MAX_WORKERS = 64
WORKER_SEED_STRIDE = TRAIN_SEED_STRIDE // MAX_WORKERS
