capwatch_add_backend(guarded EXPORT SOURCES src/guarded.cpp)
