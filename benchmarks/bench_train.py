"""Training throughput against the machine's bound (throughput issue). Same as ``navga3c bench train``."""

from navga3c.cli import app

if __name__ == "__main__":
    app(["bench", "train", "--try", "6,2,2", "--json", "benchmarks/results/train.json"])
