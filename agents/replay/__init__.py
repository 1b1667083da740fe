"""The replay buffer of whole episodes on the device (``buffer``) and Hindsight Experience Replay (``her``)."""
