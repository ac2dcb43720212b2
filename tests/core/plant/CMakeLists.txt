# tests for core/plant
