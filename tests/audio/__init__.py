"""Audio tests (a package, so the JACK fixtures are torn down when these tests end)."""
