# The planner library (sections 3-5 of the paper) lands here with issue 3; for now this
# folder holds the keylight command-line program, thin glue over the libraries.
add_subdirectory(cli)
