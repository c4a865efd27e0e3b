# capwatch_link_highway(<target>): links Google Highway privately. In the build tree that is
# hwy::hwy; an installed capwatch links libhwy by its path, so that find_package(capwatch) needs no
# find_package(hwy) (the static libraries of capwatch need libhwy at the consumer's link).
function(capwatch_link_highway target)
  get_target_property(_capwatch_hwy_library hwy::hwy LOCATION)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:hwy::hwy>
    INTERFACE $<INSTALL_INTERFACE:${_capwatch_hwy_library}>)
endfunction()
