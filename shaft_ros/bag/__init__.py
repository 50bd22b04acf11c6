"""Recording and replay in the rosbag2 (Jazzy) MCAP layout: writer, reader, recorder and player nodes, recovery.

See msg_docs/recording.md for the file layout.
"""
