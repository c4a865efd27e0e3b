capwatch_add_backend(exact EXPORT SOURCES src/exact.cpp)
