"""The sensing chain's pure stages: frame -> laser line -> 3-D points (numpy only, no cv2)."""
