"""OpenNI2 recordings and devices: the .oni file format, read and written in Python
(oni_file), and the libOpenNI2 sources a unit reads frames from (source)."""
