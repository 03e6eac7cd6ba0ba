"""The contact_sources parameter: a comma-separated list, empty for every source."""

from ubot5_planner.contact_sources import ContactSources


def test_empty_list_takes_every_source():
    sources = ContactSources("")
    assert sources.takes("deflection") and sources.takes("stall") and sources.takes("")


def test_listed_sources_only_with_spaces_and_empty_items_ignored():
    sources = ContactSources(" deflection, ,stall ")
    assert sources.names == {"deflection", "stall"}
    assert sources.takes("stall") and not sources.takes("force")
