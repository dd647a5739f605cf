# Every obstacle track known at header.stamp (an empty list means: no obstacles).
std_msgs/Header header           # frame_id "world_ned"
fleet_msgs/ObstacleTrack[] obstacles
