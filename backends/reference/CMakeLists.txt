capwatch_add_backend(reference EXPORT SOURCES src/reference.cpp LIBS quadmath)
