# The documentation: every relative link of README.md, docs/ and bench/ resolves
# (check_links.py, itself tested on a tree of broken links).
find_program(PERIDYN_DOCS_PYTHON NAMES python3 HINTS /usr/bin)
if(NOT PERIDYN_DOCS_PYTHON)
  message(WARNING "python3 not found: the documentation's tests are not registered")
  return()
endif()

add_test(NAME docs_links
         COMMAND ${PERIDYN_DOCS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_links.py
                 --root ${PROJECT_SOURCE_DIR})
add_test(NAME docs_links_checker
         COMMAND ${PERIDYN_DOCS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_check_links.py)
set_tests_properties(docs_links docs_links_checker PROPERTIES TIMEOUT 60)
