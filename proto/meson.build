# proto/: the wire protocol's spec and C codec (filled in by the daemon's issue).
