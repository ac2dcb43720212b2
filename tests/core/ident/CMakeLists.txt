# tests for core/ident
