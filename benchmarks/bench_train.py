"""Training throughput against the machine's bound. Same as ``navga3c bench train``:
the default counts (2 agents × 12 robots, 1 predictor, 1 trainer), 3 agents × 8 robots (the earlier
default), and the paper's 3 agents × 1 robot, 2 predictors, 2 trainers."""

from navga3c.cli import app

if __name__ == "__main__":
    app(["bench", "train", "--try", "3,1,1,8", "--try", "3,2,2,1", "--json", "benchmarks/results/train.json"])
