# cmake -DSPV=<file.spv> -DINC=<file.inc> -P spirv_words.cmake: the SPIR-V words of SPV as a
# comma-separated list of hexadecimal numbers (the body of a uint32_t array), little-endian.
file(READ "${SPV}" hex HEX)
string(LENGTH "${hex}" n)
math(EXPR rem "${n} % 8")
if(n EQUAL 0 OR NOT rem EQUAL 0)
  message(FATAL_ERROR "${SPV}: not a whole number of 32-bit words")
endif()
string(REGEX REPLACE "(..)(..)(..)(..)" "0x\\4\\3\\2\\1," words "${hex}")
string(REGEX REPLACE "(([^,]*,){8})" "\\1\n" words "${words}")
file(WRITE "${INC}.tmp" "${words}\n")
file(RENAME "${INC}.tmp" "${INC}")
