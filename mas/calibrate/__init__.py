"""``mas calibrate``: camera intrinsics and the laser plane from images, written into the MAS
config's ``[sensor_head]`` section. The maths without OpenCV lives in
mas.perception.calibration; this package holds the OpenCV and file-handling parts."""
