# filled by the work on tests/bench/protocol
