"""What a subscriber counts (transport/stats.py) on inputs whose answer is known by hand."""
from vrprop.transport.stats import SequenceTracker, StreamStats, percentile


def test_percentiles_are_nearest_rank_over_the_sorted_values():
    values = [float(v) for v in range(1, 102)]  # 1 .. 101: rank q * 100 is exact
    assert percentile(values, 0.0) == 1 and percentile(values, 0.5) == 51
    assert percentile(values, 0.99) == 100 and percentile(values, 1.0) == 101
    assert percentile([7.0], 0.99) == 7  # one sample is every percentile


def test_latency_in_milliseconds_of_known_capture_to_receipt_times():
    stats = StreamStats()
    assert stats.latency_ms() == {"median": None, "p99": None, "max": None, "samples": 0}
    stats.latencies_ns = [ms * 1_000_000 for ms in (9, 1, 5, 3, 7, 100, 2, 4, 6, 8, 10)]  # arrival order
    assert stats.latency_ms() == {"median": 6.0, "p99": 100.0, "max": 100.0, "samples": 11}


def test_a_jump_forward_is_a_gap_and_a_step_back_a_restart():
    stream = SequenceTracker()
    for s in (5, 6, 9, 10, 14, 2, 3, 3):
        stream.see(s)
    assert (stream.gaps, stream.missing, stream.restarts) == (2, 5, 2)  # 7-8 and 11-13 lost; 14 -> 2 and 3 -> 3


def test_streams_are_counted_apart_and_summed():
    stats = StreamStats()
    for stream, s in (("a", 0), ("b", 0), ("a", 2), ("b", 1), ("a", 3), ("b", 5)):
        stats.sequence(stream, s)
    summary = stats.as_dict()
    assert (summary["gaps"], summary["missing"], summary["restarts"]) == (2, 4, 0)
