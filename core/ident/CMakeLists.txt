# owned by the ident work; sources are added with target_sources()
