"""rosbag2 (MCAP) bags of a run: topic definitions, writer, reader."""
