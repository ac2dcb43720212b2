# owned by the protocol work; sources are added with target_sources()
