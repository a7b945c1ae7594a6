"""deixis_camera: CAMERA frames from a real video file, webcam or stream URL, in place of robot_sim's camera."""
