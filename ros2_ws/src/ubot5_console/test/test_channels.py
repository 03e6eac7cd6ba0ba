"""Latest-only delivery: a busy client skips to the newest message of every channel."""

from ubot5_console.channels import ChannelBoard, ClientCursor


def test_new_client_gets_every_channel_in_first_set_order():
    board = ChannelBoard()
    board.set("grid", "g1")
    board.set("state", "s1")
    board.set("grid", "g2")
    cursor = ClientCursor()
    assert cursor.take_due(board) == [("grid", "g2"), ("state", "s1")]
    assert cursor.take_due(board) == []


def test_busy_client_gets_only_the_newest_afterwards():
    board = ChannelBoard()
    cursor = ClientCursor()
    board.set("state", "s1")
    assert cursor.take_due(board) == [("state", "s1")]
    cursor.in_flight = 1
    for k in range(2, 50):
        board.set("state", f"s{k}")
        assert cursor.take_due(board) == []
    assert cursor.skipped_publishes == 48
    cursor.in_flight = 0
    assert cursor.take_due(board) == [("state", "s49")]


def test_unchanged_layers_are_not_resent():
    board = ChannelBoard()
    cursor = ClientCursor()
    board.set("grid", "big")
    board.set("state", "s1")
    cursor.take_due(board)
    board.set("state", "s2")
    assert cursor.take_due(board) == [("state", "s2")]
    assert board.version("grid") == 1 and board.version("state") == 2


def test_acknowledging_client_gets_at_most_two_states_ahead():
    board = ChannelBoard()
    cursor = ClientCursor(max_unacked=2)
    cursor.acknowledged()  # the page acknowledges: flow control on
    sent = []
    for k in range(1, 6):
        board.set("state", f"s{k}")
        sent += cursor.take_due(board)
    assert sent == [("state", "s1"), ("state", "s2")] and cursor.busy
    cursor.acknowledged()
    assert cursor.take_due(board) == [("state", "s5")]  # the newest, not s3
    board.set("grid", "g1")
    assert cursor.take_due(board) == []  # busy again: two states unacknowledged


def test_client_without_acknowledgements_is_not_held_back():
    board = ChannelBoard()
    cursor = ClientCursor(max_unacked=2)
    for k in range(5):
        board.set("state", f"s{k}")
        assert cursor.take_due(board) == [("state", f"s{k}")]
