# A position in an image (pixels) and a rotation about it (radians).
vision_msgs/Point2D position
float64 theta
