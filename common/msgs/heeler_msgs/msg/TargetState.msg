# The identifier's verdict for one frame. Published by perception on `target`.
uint8 WAITING=0
uint8 TRAINING=1
uint8 TRACKING=2
uint8 LOST=3
std_msgs/Header header
# Frame counter of the color/depth pair this verdict is about.
uint32 frame
uint8 state
# Track id of the target, -1 when there is none.
int32 track_id
# Target box in pixels (all 0 when there is none).
float32 u_min
float32 v_min
float32 u_max
float32 v_max
# Forward distance (m) and horizontal angle (rad, positive to the left) of the target; NaN if unknown.
float32 distance_m
float32 angle_rad
# Classifier confidence for the target, in [0, 1].
float32 confidence
# Every person of the frame with their features.
heeler_msgs/PersonFeatures[] people
# --- added by perception (appended; older readers ignore nothing they knew) ---
# The target's learnt height (m; median of its confirmed heights), NaN before it is known. A
# controller estimates the distance from it and the box when depth is missing.
float32 target_height_m
# Frames since the target was last seen (0 while it is in view).
uint32 frames_lost
# Wall-clock time (ns) of the selection this verdict follows; 0 before any selection. A new value
# means the operator (or auto-select) chose a target again.
uint64 selection_epoch
# The detector missed the target in this frame but its track coasts on (at most [perception]
# coast_frames): state is LOST, and track_id and the box say where the tracker predicts it.
bool predicted
