"""What the live view draws, computed from the graph's state: link poses, balance markers."""

#: The live view is served on loopback only (the network rule), ...
SERVE_HOST = "127.0.0.1"
#: ... on Foxglove's default port unless told otherwise (0: any free port).
DEFAULT_PORT = 8765
