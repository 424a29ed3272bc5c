"""Analysis of recorded runs: metrics, the paper's figures and reports from rosbag2 bags."""
