"""Steps/s over ROS, one master per env, against the embedded env. Same as ``navga3c bench ros``."""

from navga3c.cli import app

if __name__ == "__main__":
    app(["bench", "ros", "--json", "benchmarks/results/ros.json"])
