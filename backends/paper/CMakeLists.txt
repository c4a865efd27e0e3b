capwatch_add_backend(paper EXPORT SOURCES src/paper.cpp)
