# Turns text files into C++ string constants: cmake -DOUT=<file.cpp> -DNAMESPACE=<ns>
# -DASSETS="<symbol>=<path>|..." -P embed_assets.cmake. Each file becomes
# `extern const char* const <symbol>` holding its bytes, as raw string literals in chunks (a chunk
# ends before any ")capwatch_asset" in the text, so the file may hold anything).
string(REPLACE "|" ";" ASSETS "${ASSETS}")
set(text "// Generated from viewer/assets by cmake/embed_assets.cmake; do not edit.\n")
string(APPEND text "namespace ${NAMESPACE} {\n")
foreach(entry IN LISTS ASSETS)
  string(FIND "${entry}" "=" eq)
  string(SUBSTRING "${entry}" 0 ${eq} symbol)
  math(EXPR start "${eq} + 1")
  string(SUBSTRING "${entry}" ${start} -1 path)
  file(READ "${path}" content)
  string(FIND "${content}" ")capwatch_asset\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${path} holds the raw string delimiter )capwatch_asset\"")
  endif()
  string(APPEND text "extern const char* const ${symbol};\n")
  string(APPEND text "const char* const ${symbol} = R\"capwatch_asset(${content})capwatch_asset\";\n")
endforeach()
string(APPEND text "}  // namespace ${NAMESPACE}\n")
file(WRITE "${OUT}.new" "${text}")
file(COPY_FILE "${OUT}.new" "${OUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUT}.new")
