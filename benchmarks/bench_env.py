"""Environment throughput. Same as ``navga3c bench env``; arguments are passed on."""

from navga3c.cli import app

if __name__ == "__main__":
    app(["bench", "env", "--json", "benchmarks/results/env.json"])
