# Warnings on for our own targets only; system headers stay quiet.
function(handtrack_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wunused -Wnull-dereference)
endfunction()
