"""Re-identification: identity crops from MOT ground truth, training and evaluation of the appearance CNN.

ROS-free. ``data`` cuts identity crops, ``train`` trains ``detection.embedding``'s DeepSORT-style network
(batch-hard triplet + cosine-softmax), ``evaluate`` measures rank-1 / mAP on held-out identities.
"""
