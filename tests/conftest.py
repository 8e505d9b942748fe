def pytest_configure(config):
    config.addinivalue_line("markers", "cluster: starts a two-node Ray cluster on loopback (part of the normal "
                            "suite, ~30-60 s; deselect with -m 'not cluster')")
