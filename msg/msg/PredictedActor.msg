# A detected actor and its predicted future, in the frame of the enclosing message's header.
# The actor's track: the same id in every frame while it is tracked, never reused within a run;
# 0 when it joined no track (a score below tracker.min_birth_score, or tracker.max_tracks live).
uint32 track_id
# The model's classification head's most probable vehicle class; UNKNOWN when that class is
# less likely than the head's min_confidence, or the model has no classification head.
ActorClass classification
# Detection confidence in [0, 1].
float32 score
# Box centre [m] and heading (rotation about +z) at the header stamp.
geometry_msgs/Pose pose
# Box size: length along the heading, width across it, height [m].
float64 length
float64 width
float64 height
# Predicted waypoints, in increasing time_from_start (the paper: every 0.5 s for 3 s).
Waypoint[] trajectory
