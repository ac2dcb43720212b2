# filled by the work on tests/core/json
