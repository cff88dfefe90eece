# client library and CLI
