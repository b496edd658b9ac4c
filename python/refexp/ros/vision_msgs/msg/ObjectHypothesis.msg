# A class the object may be, and how sure the detector is of it.
string class_id
float64 score
