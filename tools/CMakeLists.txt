# Programs that exercise cotrack as a whole rather than demonstrate it.
add_subdirectory(campaign)
