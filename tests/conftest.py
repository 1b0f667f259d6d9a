"""Suite-wide collection order: the tests marked ``slow`` run first, in their files' order, then the rest. Under
``pytest -n 2`` (scripts/test.sh) the two workers share the long tests out at the start and finish on short
ones together, instead of one worker ending the run alone on a long test."""


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # a stable sort: the order otherwise kept
