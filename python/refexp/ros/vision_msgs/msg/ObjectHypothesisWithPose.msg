# A class hypothesis with the object's pose.
vision_msgs/ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose
