"""Analysis of recorded runs: metrics, the paper's figures and reports from rosbag2 bags.

Modules (no rclpy: bags from any machine, MCAP or sqlite3, are read with rosbags):

- ``reading``: ``read_bag(path, overrides) -> BagData`` (numpy series per topic role, recorded
  parameters from the bag's custom_data, the controller's safe stop from /diagnostics); every
  input problem raises ``BagError``.
- ``metrics``: pure numpy functions (``align_by_stamp``, ``rms``, ``band_time``, ``loop_timing``,
  ...) and ``compute_metrics(data, band, rate_override) -> dict`` (the flat metrics.json; the
  force-tracking metrics end at the safe stop when there is one).
- ``figures``: Fig. 4-9 of the paper and the comparison figures (matplotlib Agg).
- ``report``: report.md per bag and comparison.md.
- ``cli``: the ``kb_bag_analyze`` console script.
"""
