"""ROS 2 on heeler's wire: type hashes, rmw_zenoh naming and attachments, the tf tree."""
