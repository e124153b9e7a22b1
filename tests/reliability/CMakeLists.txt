# Reliability tests (docs/reliability.md): the real cpsim binary on bad input,
# numerics at the CLI level, determinism, interruption and limits.
include(${CMAKE_CURRENT_SOURCE_DIR}/tests.cmake)
