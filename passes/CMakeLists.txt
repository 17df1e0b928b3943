add_subdirectory(post)
add_subdirectory(sources)
