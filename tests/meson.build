# tests/: suites 'unit', 'integration' (and later 'browser').
