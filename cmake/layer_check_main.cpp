int main() { return 0; }  // linked with every object of the lower layers: see CMakeLists.txt
