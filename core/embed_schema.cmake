file(READ ${INPUT} content)
# A raw string literal with a delimiter that cannot occur in the schema.
file(WRITE ${OUTPUT} "namespace peridyn::detail {\nextern const char* const case_schema_text = R\"peridyn_schema(${content})peridyn_schema\";\n}\n")
