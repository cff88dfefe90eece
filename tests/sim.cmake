# simulator tests
