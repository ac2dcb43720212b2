# owned by the json work; sources are added with target_sources()
