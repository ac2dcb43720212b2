# owned by the plant work; sources are added with target_sources()
