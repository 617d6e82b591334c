"""rosbag2 bags: the folder `ros2 bag record -s mcap` writes (``metadata.yaml`` and one
``.mcap`` file written as rosbag2's MCAP storage writes it), written (`write_bag`) and
read back as a recording of a goal's run (`read_recording`)."""
