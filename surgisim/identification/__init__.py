"""Models identified from what the loop itself records: the loop's delay and the drives' lag
from the commands issued and the encoders read (drives.py)."""
