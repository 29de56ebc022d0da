add_subdirectory(hold)
add_subdirectory(spf)
add_subdirectory(apf)
add_subdirectory(hsapf)
