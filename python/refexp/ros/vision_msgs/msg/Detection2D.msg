# One detected object in an image: its class hypotheses, its box, and an id (a track id when
# the detector tracks).
std_msgs/Header header
vision_msgs/ObjectHypothesisWithPose[] results
vision_msgs/BoundingBox2D bbox
string id
