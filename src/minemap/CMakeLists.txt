# One folder per pipeline stage; each builds the library minemap::<folder>.
add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(io)
add_subdirectory(cloud)
add_subdirectory(eval)
add_subdirectory(report)
